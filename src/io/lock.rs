//! One writer per folder: a run folder or a sweep folder is written by one process at a time.
//!
//! A writer holds an advisory lock ([`std::fs::File::try_lock`], `flock` on Unix) on the
//! folder's [`FILE`] and writes its pid and command line into it. A second writer is refused
//! at once, naming the holder. The operating system releases the lock of a process that ends
//! however it ends (a SIGKILL too); the file then still holds the dead writer's pid, and the
//! next writer takes the lock over with a note saying so. A writer that ends normally empties
//! the file. Readers (render, export, read_run) never look at the lock. The lock file must be
//! a regular file: a symbolic link is not followed and a FIFO or other special file is refused,
//! naming what it is.
//!
//! Within one process a thread that holds a folder's lock may take it again (a sweep holds
//! its folder and writes sweep.csv through the same call that Python's sweep uses); another
//! thread of the process is refused like another process.

use anyhow::{anyhow, bail, Context, Result};
use std::fs::{File, OpenOptions, TryLockError};
use std::io::{Read, Seek, Write};
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::thread::ThreadId;

/// The lock file in a folder.
pub const FILE: &str = ".lock";

/// The folders this process holds, with the thread that took each.
static HELD: Mutex<Vec<(PathBuf, ThreadId)>> = Mutex::new(Vec::new());

/// A folder's lock, held until dropped.
#[derive(Debug)]
pub struct FolderLock {
    /// The lock file; None when this thread held the folder already (nothing to release).
    file: Option<File>,
    key: PathBuf,
}

impl Drop for FolderLock {
    fn drop(&mut self) {
        if let Some(f) = self.file.take() {
            // empty: a lock file with a pid in it is one its writer did not end cleanly
            let _ = f.set_len(0);
            let _ = f.unlock();
            let mut held = HELD.lock().unwrap_or_else(|p| p.into_inner());
            held.retain(|(p, _)| *p != self.key);
        }
    }
}

/// Who holds (or held) a lock, from its file: (pid, command line).
fn holder(text: &str) -> Option<(u32, String)> {
    let mut lines = text.lines();
    let pid = lines.next()?.strip_prefix("pid ")?.trim().parse().ok()?;
    let command = lines
        .next()
        .and_then(|l| l.strip_prefix("command "))
        .unwrap_or("")
        .to_string();
    Some((pid, command))
}

/// Whether process `pid` is alive (where the platform says; else taken to be). A process that
/// has ended but whose parent has not yet waited for it (a zombie) is not.
fn alive(pid: u32) -> bool {
    let proc = Path::new("/proc");
    if !proc.join("self").exists() {
        return true;
    }
    match std::fs::read_to_string(proc.join(pid.to_string()).join("stat")) {
        // "PID (NAME) STATE …": the state follows the name's closing parenthesis
        Ok(stat) => stat
            .rsplit_once(')')
            .and_then(|(_, rest)| rest.split_whitespace().next())
            .is_none_or(|state| !matches!(state, "Z" | "X")),
        Err(_) => false,
    }
}

/// This process's command line, as the lock file holds it.
fn command_line() -> String {
    std::env::args()
        .map(|a| if a.contains(' ') { format!("{a:?}") } else { a })
        .collect::<Vec<_>>()
        .join(" ")
        .replace('\n', " ")
}

/// What a file that is not a regular file is, in words ("a symbolic link to ../x", "a FIFO
/// (named pipe)", …); None for a regular file or one that does not exist.
fn not_regular(path: &Path) -> Option<String> {
    let m = std::fs::symlink_metadata(path).ok()?;
    let t = m.file_type();
    if t.is_file() {
        return None;
    }
    if t.is_symlink() {
        return Some(match std::fs::read_link(path) {
            Ok(to) => format!("a symbolic link to {}", to.display()),
            Err(_) => "a symbolic link".to_string(),
        });
    }
    if t.is_dir() {
        return Some("a folder".to_string());
    }
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        if t.is_fifo() {
            return Some("a FIFO (named pipe)".to_string());
        }
        if t.is_socket() {
            return Some("a socket".to_string());
        }
        if t.is_char_device() {
            return Some("a character device".to_string());
        }
        if t.is_block_device() {
            return Some("a block device".to_string());
        }
    }
    Some("not a regular file".to_string())
}

/// The refusal of a lock file that is `what` (not a regular file).
fn refused(path: &Path, what: &str) -> anyhow::Error {
    anyhow!(
        "the lock file {} is {what}, not a regular file: refused (a lock is never taken through a \
         link or on a special file); remove it and try again",
        path.display()
    )
}

/// Opens (or creates) the lock file `path`, which must be a regular file: a symbolic link is
/// not followed (it could point at any file, which the lock would then empty) and a special
/// file (a FIFO would block the open or the read for ever) is refused, naming what it is.
fn open(path: &Path) -> Result<File> {
    if let Some(what) = not_regular(path) {
        return Err(refused(path, &what));
    }
    let mut options = OpenOptions::new();
    options.read(true).write(true).create(true).truncate(false);
    #[cfg(unix)]
    {
        use std::os::unix::fs::OpenOptionsExt;
        // checked again by the open itself: a link made since is not followed, a FIFO made
        // since does not block it
        options.custom_flags(libc::O_NOFOLLOW | libc::O_NONBLOCK);
    }
    let file = options.open(path).map_err(|e| match not_regular(path) {
        Some(what) => refused(path, &what),
        None => anyhow!(e).context(format!("cannot open the lock file {}", path.display())),
    })?;
    let m = file
        .metadata()
        .with_context(|| format!("cannot read the lock file {}", path.display()))?;
    if !m.is_file() {
        return Err(refused(
            path,
            &not_regular(path).unwrap_or_else(|| "not a regular file".to_string()),
        ));
    }
    Ok(file)
}

/// Takes `dir`'s lock (creating the folder when it does not exist) for `what` (e.g. "a run",
/// "a sweep", in the messages). Refused at once when another writer holds it, naming its pid
/// and command line; a lock left by a process that ended is taken over, with a note.
pub fn lock(dir: &Path, what: &str) -> Result<FolderLock> {
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let key = dir.canonicalize().unwrap_or_else(|_| dir.to_path_buf());
    let me = std::thread::current().id();
    {
        let held = HELD.lock().unwrap_or_else(|p| p.into_inner());
        match held.iter().find(|(p, _)| *p == key) {
            Some((_, t)) if *t == me => return Ok(FolderLock { file: None, key }),
            Some(_) => bail!(
                "{} is being written by another thread of this process (pid {}): one writer per \
                 folder; give another folder",
                dir.display(),
                std::process::id()
            ),
            None => {}
        }
    }
    let path = dir.join(FILE);
    let mut file = open(&path)?;
    match file.try_lock() {
        Ok(()) => {}
        Err(TryLockError::WouldBlock) => {
            let mut text = String::new();
            let _ = file.read_to_string(&mut text);
            let who = match holder(&text) {
                Some((pid, command)) => format!("pid {pid} (`{command}`)"),
                None => "another process (it has not written its pid yet)".to_string(),
            };
            bail!(
                "{} is being written by {who}, which holds {}: one writer per folder; wait for it \
                 to end, or give {what} another folder",
                dir.display(),
                path.display()
            );
        }
        Err(TryLockError::Error(e)) => {
            return Err(anyhow!(e)).with_context(|| format!("cannot lock {}", path.display()))
        }
    }
    let mut text = String::new();
    let _ = file.read_to_string(&mut text);
    if let Some((pid, command)) = holder(&text) {
        let how = if alive(pid) {
            "which no longer holds it"
        } else {
            "no longer running"
        };
        eprintln!(
            "note: took over the lock on {} left by pid {pid} (`{command}`, {how})",
            dir.display()
        );
    }
    let mine = format!("pid {}\ncommand {}\n", std::process::id(), command_line());
    file.set_len(0)
        .and_then(|()| file.rewind())
        .and_then(|()| file.write_all(mine.as_bytes()))
        .and_then(|()| file.flush())
        .with_context(|| format!("cannot write the lock file {}", path.display()))?;
    HELD.lock()
        .unwrap_or_else(|p| p.into_inner())
        .push((key.clone(), me));
    Ok(FolderLock {
        file: Some(file),
        key,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Within one process: the thread holding a folder may take it again; another thread is
    /// refused at once, naming this process, until the holder lets go (issue 44: the refusal
    /// had no test; `Some(_) => bail!` turned to an Ok now fails it: mutation-checked).
    #[test]
    fn another_thread_of_this_process_is_refused_the_folder_it_does_not_hold() {
        let dir =
            std::env::temp_dir().join(format!("vibrobed-lock-threads-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let held = lock(&dir, "a run").expect("the first lock");
        let again = lock(&dir, "a run").expect("the holding thread takes it again");
        drop(again);
        let d = dir.clone();
        let other = std::thread::spawn(move || lock(&d, "a run").map(|_| ()))
            .join()
            .unwrap();
        let e = format!("{:#}", other.expect_err("another thread is refused"));
        println!("another thread: {e}");
        assert!(
            e.contains("another thread of this process")
                && e.contains(&format!("pid {}", std::process::id())),
            "{e}"
        );
        drop(held);
        let d = dir.clone();
        let after = std::thread::spawn(move || lock(&d, "a run").map(|_| ()))
            .join()
            .unwrap();
        assert!(after.is_ok(), "free once the holder let go: {after:?}");
        let _ = std::fs::remove_dir_all(&dir);
    }
}
