//! Files written whole: a temporary file beside the target renamed over it, so that a reader
//! never sees half a file; and a file's text quoted short in a message.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

/// Writes `path` atomically: `write` fills a temporary file beside it (PATH.EXT where `ext`
/// is the file's extension followed by `.tmp`), which is then renamed over `path`. A write
/// that fails removes the temporary file, so none is left behind.
pub fn atomic(
    path: &Path,
    write: impl FnOnce(&mut BufWriter<File>) -> std::io::Result<()>,
) -> std::io::Result<()> {
    let mut name = path.as_os_str().to_owned();
    name.push(".tmp");
    let tmp = PathBuf::from(name);
    let result = (|| {
        let mut out = BufWriter::new(File::create(&tmp)?);
        write(&mut out)?;
        out.flush()?;
        drop(out);
        std::fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

/// Writes `text` to `path` atomically ([`atomic`]).
pub fn write_atomic(path: &Path, text: &str) -> std::io::Result<()> {
    atomic(path, |out| out.write_all(text.as_bytes()))
}

/// [`write_atomic`] of bytes.
pub fn write_atomic_bytes(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    atomic(path, |out| out.write_all(bytes))
}

/// `text` cut to 60 characters for a message.
pub(crate) fn shorten(text: &str) -> String {
    if text.chars().count() > 60 {
        let cut: String = text.chars().take(60).collect();
        format!("{cut}…")
    } else {
        text.to_string()
    }
}
