//! Pictures and files: a hand-made configuration drawn and checked pixel by pixel, the VTK
//! files parsed back, the LAMMPS dump round-tripped, a run rendered and exported.

mod common;

use vibrobed::common::layout::{Particle, Wall};
use vibrobed::io::export::{lammps_frame, pvd, read_lammps};
use vibrobed::io::output::Snapshot;
use vibrobed::io::render::{Scene, BLACK, TRACER, WHITE};

fn scene() -> Scene {
    let (w, h) = (0.01f32, 0.01f32);
    Scene {
        width: w as f64,
        height: h as f64,
        walls: vec![
            Wall {
                a: [0.0, 0.0],
                b: [w, 0.0],
            },
            Wall {
                a: [0.0, 0.0],
                b: [0.0, h],
            },
            Wall {
                a: [w, 0.0],
                b: [w, h],
            },
            Wall {
                a: [0.0, h],
                b: [w, h],
            },
        ],
        colours: vec![[48, 96, 255], [224, 48, 32]],
        names: vec!["glass".into(), "bronze".into()],
        overlay: vibrobed::io::render::Overlay::None,
        arrows: false,
        frequency: 30.0,
        gamma: 2.0,
        amplitude: 1e-3,
        tracer: true,
        scale: 20_000.0,
    }
}

fn particle(x: f32, z: f32, species: u32) -> Particle {
    Particle {
        pos: [x, z],
        radius: 5e-4,
        species,
        vel: [0.1, -0.2],
        omega: 3.0,
        ..Default::default()
    }
}

fn snapshot() -> Snapshot {
    Snapshot {
        t: 0.125,
        step: 42,
        base_z: 5e-4,
        particles: vec![
            particle(0.005, 0.0015, 1),
            particle(0.003, 0.003, 0),
            particle(0.007, 0.005, 1),
        ],
    }
}

#[test]
fn frame_has_species_colours_at_centres_tracer_green_walls_black_background_white() {
    let sc = scene();
    let snap = snapshot();
    let c = sc.frame(&snap, &[], None);
    let at = |x: f64, z: f64| {
        let (px, py) = sc.to_px(x, z);
        c.get(px as u32, py as u32)
    };
    assert_eq!(at(0.003, 0.003), sc.colours[0], "species 0 at its centre");
    assert_eq!(at(0.007, 0.005), sc.colours[1], "species 1 at its centre");
    assert_eq!(
        at(0.005, 0.0015),
        TRACER,
        "the tracer (particle 0) is green"
    );
    // the base is drawn where the base is now: 0.5 mm up
    assert_eq!(
        at(0.002, 5e-4),
        BLACK,
        "the base wall at its current height"
    );
    assert_eq!(at(0.0, 0.004), BLACK, "the left wall");
    assert_eq!(at(0.005, 0.008), WHITE, "the background");
    // nothing of the walls where the base was at rest
    assert_eq!(at(0.002, 0.0), WHITE, "no wall where the base is not");
}

/// The scale bar below the container is as long as its label says (in mm, at the frame's
/// scale), and the label above it is drawn in the shipped font: anti-aliased, so grey
/// levels between black and white, which no bitmap font has.
#[test]
fn a_frame_has_a_scale_bar_in_mm_and_its_label_in_the_shipped_font() {
    let sc = scene();
    let c = sc.frame(&snapshot(), &[], None);
    let (mm, px) = sc.scale_bar();
    let (_, base) = sc.to_px(0.0, -sc.amplitude);
    // the longest run of black pixels on a row below the container
    let longest = (base.ceil() as u32 + 1..c.h)
        .map(|y| {
            let (mut best, mut run) = (0u32, 0u32);
            for x in 0..c.w {
                run = if c.get(x, y) == BLACK { run + 1 } else { 0 };
                best = best.max(run);
            }
            best
        })
        .max()
        .unwrap();
    println!(
        "scale bar: {mm} mm = {px:.1} px at {} px/mm; drawn {longest} px long",
        sc.scale * 1e-3
    );
    assert_eq!(mm, 2.0, "a fifth of the 10 mm cell rounds down to 2 mm");
    assert!(
        (longest as f64 - px).abs() <= 1.0,
        "the bar is {longest} px, its {mm} mm are {px} px"
    );
    let (_, top) = sc.to_px(0.0, sc.height + sc.amplitude);
    let mut ink = 0;
    let mut grey = 0;
    for y in 0..top.floor() as u32 - 1 {
        for x in 0..c.w {
            let [r, g, b] = c.get(x, y);
            if (r, g, b) != (255, 255, 255) {
                ink += 1;
            }
            if r == g && g == b && (40..215).contains(&r) {
                grey += 1;
            }
        }
    }
    println!("label strip: {ink} inked pixels, {grey} of them grey");
    assert!(
        ink > 150 && grey > 60,
        "the label strip has {ink} inked pixels, {grey} grey: no anti-aliased text"
    );
}

/// A frame reads on its own: under the scale bar a key with each species' colour (and the
/// tracer's), and with an overlay a colour bar in the overlay's own map — greys for ε, white
/// where there are no particles, teal to ochre for the pressure — with its name and ends
/// written beside it, and a row for the arrows' scale. Neither map has a shade near a
/// species' colour.
#[test]
fn a_frame_has_a_key_of_its_species_and_the_overlays_colour_bar() {
    use vibrobed::io::render::{pressure_shade, void_shade, GasFrame, Overlay};
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/mixture-a.toml");
    let model = vibrobed::app::run::prepare(&path, None).unwrap();
    let g = model.gas.unwrap();
    // ε from 0.3 at the base to 1 at the top, p from −50 Pa on the left to +50 Pa on the right
    let (nx, nz) = (g.nx as usize, g.nz as usize);
    let cells: Vec<[f32; 4]> = (0..nx * nz)
        .map(|k| {
            let (i, j) = ((k % nx) as f32, (k / nx) as f32);
            let eps = 0.3 + 0.7 * j / (nz - 1) as f32;
            [eps, 100.0 * (i / (nx - 1) as f32 - 0.5), 0.1, 0.2]
        })
        .collect();
    let gf = GasFrame {
        g: &g,
        cells: &cells,
    };
    let plain = vibrobed::io::export::scene(&model, 24_000.0);
    let snap = snapshot();
    // grey pixels of anti-aliased text within half a text height of the row's centre line
    let ink = |c: &vibrobed::io::render::Canvas, y: f64, x0: f64, x1: f64| {
        let half = (c.w as f64 / 34.0 / 2.0).round() as u32;
        let yc = y.round() as u32;
        (yc - half..yc + half)
            .flat_map(|y| (x0.max(0.0) as u32..(x1 as u32).min(c.w)).map(move |x| (x, y)))
            .filter(|&(x, y)| {
                let [r, g, b] = c.get(x, y);
                r == g && g == b && (40..215).contains(&r)
            })
            .count()
    };
    for (overlay, arrows) in [(Overlay::VoidFraction, false), (Overlay::Pressure, true)] {
        let sc = vibrobed::io::render::Scene {
            overlay,
            arrows,
            ..plain.clone()
        };
        let c = sc.frame(&snap, &[], Some(&gf));
        assert_eq!(sc.key_rows(), 2 + arrows as usize);
        assert!(
            sc.size().1 > plain.size().1,
            "the overlay's rows add to the frame"
        );
        // the species' row: each colour, and the tracer's, only there below the container
        let y0 = sc.key_row_y(0);
        let (_, bottom) = sc.to_px(0.0, -sc.amplitude);
        let below = |colour: [u8; 3]| {
            (bottom.ceil() as u32 + 1..c.h)
                .flat_map(|y| (0..c.w).map(move |x| (x, y)))
                .filter(|&(x, y)| c.get(x, y) == colour)
                .map(|(_, y)| y as f64)
                .collect::<Vec<_>>()
        };
        for (name, colour) in [
            ("glass", sc.colours[0]),
            ("bronze", sc.colours[1]),
            ("tracer", TRACER),
        ] {
            let at = below(colour);
            println!("{overlay:?}: key of {name}: {} px of its colour", at.len());
            assert!(at.len() > 30, "no {name} in the key ({} px)", at.len());
            assert!(
                at.iter()
                    .all(|y| (y - y0).abs() < 0.6 * sc.size().0 as f64 / 34.0 + 2.0),
                "{name}'s colour below the container outside the key's row"
            );
        }
        // the colour bar: its ends in the map's end colours, each pixel of it the map's
        let y1 = sc.key_row_y(1);
        let (b0, b1) = sc.colour_bar_span(&gf, overlay);
        let bar: Vec<[u8; 3]> = (b0.ceil() as u32 + 1..b1.floor() as u32 - 1)
            .map(|x| c.get(x, y1.round() as u32))
            .collect();
        let (lo, hi) = match overlay {
            Overlay::Pressure => (pressure_shade(-1.0), pressure_shade(1.0)),
            _ => (void_shade(0.3), void_shade(1.0)),
        };
        // within the change of two of the bar's pixels (the map's 115–165 levels over ~190 px)
        let close = |a: [u8; 3], b: [u8; 3]| (0..3).all(|k| a[k].abs_diff(b[k]) <= 6);
        println!(
            "{overlay:?}: colour bar {:.0}–{:.0} px: {:?} … {:?} (map ends {lo:?}, {hi:?})",
            b0,
            b1,
            bar[0],
            bar[bar.len() - 1]
        );
        assert!(bar.len() > 100, "the bar is {} px long", bar.len());
        assert!(close(bar[0], lo) && close(bar[bar.len() - 1], hi));
        if overlay == Overlay::VoidFraction {
            assert!(
                bar.iter().all(|[r, g, b]| r == g && g == b),
                "ε's bar: greys"
            );
            assert!(bar.windows(2).all(|w| w[0][0] <= w[1][0]), "ε's bar rises");
        }
        // its name (left of it) and ends are written: anti-aliased text on the bar's row
        let name_ink = ink(&c, y1, 0.0, b0);
        let end_ink = ink(&c, y1, b1 + 2.0, c.w as f64);
        println!("{overlay:?}: text left of the bar {name_ink} px, right {end_ink} px");
        assert!(
            name_ink > 20 && end_ink > 2,
            "the bar's name or end unwritten"
        );
        if arrows {
            let a = ink(&c, sc.key_row_y(2), 0.0, c.w as f64);
            println!("arrows' row: {a} px of text");
            assert!(a > 20, "the arrows' scale unwritten");
        }
    }
    // the maps: ε = 1 (no particles) white, every ε a grey; the pressure's shades far from
    // both species' colours
    assert_eq!(void_shade(1.0), WHITE);
    let far = |a: [u8; 3], b: [u8; 3]| (0..3).map(|k| a[k].abs_diff(b[k]) as u32).sum::<u32>();
    for k in 0..=20 {
        let s = k as f64 / 10.0 - 1.0;
        let [r, g, b] = void_shade(0.3 + 0.35 * (s + 1.0));
        assert!(r == g && g == b);
        for sp in &plain.colours {
            let d = far(pressure_shade(s), *sp).min(far([r, g, b], *sp));
            assert!(
                d > 150,
                "a shade at {s} is {d} from a species colour {sp:?}"
            );
        }
    }
}

/// The tracer's path is kept in the container's frame: points given relative to the base are
/// drawn relative to where the base is now, inside the cell, not where the lab frame had them.
#[test]
fn the_tracer_path_is_drawn_in_the_container_frame() {
    let sc = scene();
    let snap = snapshot();
    // a horizontal path 1.5 mm above the base, left of every particle
    let trail = [[0.0008, 0.0015], [0.0022, 0.0015]];
    let c = sc.frame(&snap, &trail, None);
    let at = |x: f64, z: f64| {
        let (px, py) = sc.to_px(x, z);
        c.get(px as u32, py as u32)
    };
    let lifted = at(0.0015, 0.0015 + snap.base_z);
    let lab = at(0.0015, 0.0015);
    println!("path pixel at the base's height + 1.5 mm: {lifted:?}; at 1.5 mm in the lab: {lab:?}");
    assert_eq!(lifted, TRACER, "the path, 1.5 mm above the moved base");
    assert_eq!(lab, WHITE, "nothing where the lab frame would put the path");
}

/// The frames' default scale draws the smallest particle of every shipped scenario at least
/// 10 px across, the container at least 600 px across, within the largest frame.
#[test]
fn default_frames_draw_the_smallest_particle_ten_pixels_across() {
    for path in common::shipped_scenarios() {
        let model = vibrobed::app::run::prepare(&path, None).unwrap();
        let scale = vibrobed::io::export::frame_scale(&model);
        let d_min = model
            .scenario
            .species
            .iter()
            .map(|s| s.diameter)
            .fold(f64::INFINITY, f64::min);
        let sc = vibrobed::io::export::scene(&model, scale);
        let (w, h) = sc.size();
        println!(
            "{}: {:.1} px/mm, smallest particle {:.1} px, frame {w} × {h} px",
            path.file_stem().unwrap().to_string_lossy(),
            scale * 1e-3,
            d_min * scale
        );
        assert!(
            d_min * scale >= 10.0 - 1e-9,
            "smallest particle {} px",
            d_min * scale
        );
        assert!(model.scenario.container.width * scale >= 600.0 - 1e-9);
        assert!(w.max(h) <= Scene::MAX_SIDE);
    }
}

/// A VTK XML file with its arrays appended raw, read as the format's specification lays it
/// out (VTK file formats, "XML File Formats": `<AppendedData encoding="raw">`, an underscore,
/// then per array a UInt64 byte count and its little-endian values at the array's `offset`),
/// by code of this test's own and a strict XML parser (roxmltree), not the writer's: every
/// `DataArray` found by the elements enclosing it (e.g. `Points`, `PointData/radius`), its
/// values as f64, and the root's attributes. A block whose byte count disagrees with the
/// array's size or runs past the file fails.
struct VtkRead {
    arrays: std::collections::BTreeMap<String, Vec<f64>>,
    /// (element, attribute) → value, for every element of the XML.
    attributes: std::collections::BTreeMap<(String, String), String>,
}

fn read_vtk_appended(bytes: &[u8]) -> VtkRead {
    let marker = b"<AppendedData encoding=\"raw\">";
    let at = bytes
        .windows(marker.len())
        .position(|w| w == marker)
        .expect("an AppendedData block, raw");
    let head = std::str::from_utf8(&bytes[..at]).expect("the XML part is UTF-8");
    let rest = &bytes[at + marker.len()..];
    let underscore = rest
        .iter()
        .position(|&b| b == b'_')
        .expect("the '_' before the data");
    let closing = b"\n</AppendedData>\n</VTKFile>\n";
    let blob = rest[underscore + 1..]
        .strip_suffix(closing)
        .expect("the file ends with </AppendedData> and </VTKFile>");
    let xml = format!("{head}</VTKFile>");
    let doc = roxmltree::Document::parse(&xml).expect("the XML part parses");
    let root = doc.root_element();
    assert_eq!(root.tag_name().name(), "VTKFile");
    assert_eq!(root.attribute("byte_order"), Some("LittleEndian"));
    assert_eq!(root.attribute("header_type"), Some("UInt64"));
    let mut arrays = std::collections::BTreeMap::new();
    let mut attributes = std::collections::BTreeMap::new();
    for node in doc.descendants().filter(|n| n.is_element()) {
        for a in node.attributes() {
            attributes.insert(
                (node.tag_name().name().to_string(), a.name().to_string()),
                a.value().to_string(),
            );
        }
        if node.tag_name().name() != "DataArray" {
            continue;
        }
        assert_eq!(node.attribute("format"), Some("appended"));
        let offset: usize = node.attribute("offset").unwrap().parse().unwrap();
        let components: usize = node
            .attribute("NumberOfComponents")
            .map_or(1, |c| c.parse().unwrap());
        let (size, decode): (usize, fn(&[u8]) -> f64) = match node.attribute("type").unwrap() {
            "Float32" => (4, |b| f32::from_le_bytes(b.try_into().unwrap()) as f64),
            "Float64" => (8, |b| f64::from_le_bytes(b.try_into().unwrap())),
            "Int32" => (4, |b| i32::from_le_bytes(b.try_into().unwrap()) as f64),
            "Int64" => (8, |b| i64::from_le_bytes(b.try_into().unwrap()) as f64),
            t => panic!("a DataArray of type {t}"),
        };
        let count = u64::from_le_bytes(blob[offset..offset + 8].try_into().unwrap()) as usize;
        let data = blob
            .get(offset + 8..offset + 8 + count)
            .expect("the block lies within the file");
        assert_eq!(count % (size * components), 0, "a block of whole items");
        let path: Vec<&str> = node
            .ancestors()
            .skip(1)
            .filter(|n| n.is_element())
            .map(|n| n.tag_name().name())
            .take_while(|&n| n != "Piece")
            .collect();
        let mut name: Vec<&str> = path.into_iter().rev().collect();
        if let Some(n) = node.attribute("Name") {
            name.push(n);
        }
        arrays.insert(name.join("/"), data.chunks(size).map(decode).collect());
    }
    VtkRead { arrays, attributes }
}

/// The binary VTK files, read back as the format's specification lays them out (by the
/// test's reader above, not the writer's code): counts, centres (f64), radii, species,
/// velocities, connectivity, and the gas grid's extent, spacing and fields.
#[test]
fn vtk_files_read_back_as_the_format_lays_them_out() {
    use vibrobed::io::export::{vti, vtp};
    let snap = snapshot();
    let bytes = vtp(&snap);
    let vtk = read_vtk_appended(&bytes);
    println!("vtp arrays: {:?}", vtk.arrays.keys().collect::<Vec<_>>());
    let n: usize = vtk.attributes[&("Piece".into(), "NumberOfPoints".into())]
        .parse()
        .unwrap();
    assert_eq!(n, 3);
    let array = |name: &str| -> &Vec<f64> {
        vtk.arrays
            .get(name)
            .unwrap_or_else(|| panic!("no {name} in the vtp"))
    };
    let pts = array("Points");
    assert_eq!(pts.len(), 3 * n);
    let c = snap.particles[1].centre();
    assert_eq!((pts[3], pts[4], pts[5]), (c[0], 0.0, c[1]));
    assert_eq!(array("PointData/radius"), &vec![5e-4f32 as f64; 3]);
    assert_eq!(array("PointData/species"), &vec![1.0, 0.0, 1.0]);
    let v = array("PointData/velocity");
    assert_eq!(v.len(), 9);
    assert_eq!(
        (v[3], v[5]),
        (
            snap.particles[1].vel[0] as f64,
            snap.particles[1].vel[1] as f64
        )
    );
    // one vertex a particle: connectivity 0..n, offsets 1..=n
    assert_eq!(array("Verts/connectivity"), &vec![0.0, 1.0, 2.0]);
    assert_eq!(array("Verts/offsets"), &vec![1.0, 2.0, 3.0]);
    println!("vtp of 3 particles: {} bytes, read back", bytes.len());
    // a torn block is caught: the last array's byte count past the file's end
    let mut torn = bytes.clone();
    let cut = torn.len() - 40;
    torn.truncate(cut);
    torn.extend_from_slice(b"\n</AppendedData>\n</VTKFile>\n");
    assert!(
        std::panic::catch_unwind(|| read_vtk_appended(&torn)).is_err(),
        "a file cut short reads as whole"
    );

    let mut g = vibrobed::common::gas::GasParams {
        nx: 3,
        nz: 2,
        h: [1e-3, 2e-3],
        slab: 5e-4,
        ..Default::default()
    };
    g.every = 1;
    let cells: Vec<[f32; 4]> = (0..6)
        .map(|k| [0.4 + 0.1 * k as f32, k as f32, 0.0, -1.0])
        .collect();
    let vtk = read_vtk_appended(&vti(&g, 1e-4, &cells));
    let at = |e: &str, a: &str| vtk.attributes[&(e.to_string(), a.to_string())].clone();
    println!(
        "vti extent {:?}, spacing {:?}",
        at("ImageData", "WholeExtent"),
        at("ImageData", "Spacing")
    );
    assert_eq!(at("ImageData", "WholeExtent"), "0 3 0 1 0 2");
    let spacing: Vec<f64> = at("ImageData", "Spacing")
        .split(' ')
        .map(|x| x.parse().unwrap())
        .collect();
    assert_eq!(spacing, vec![1e-3, 5e-4, 2e-3]);
    let eps = &vtk.arrays["CellData/eps"];
    assert_eq!(eps, &cells.iter().map(|c| c[0] as f64).collect::<Vec<_>>());
    assert_eq!(vtk.arrays["CellData/velocity"].len(), 3 * 6);

    let collection = pvd(&[(0.0, "a.vtp".into()), (0.01, "b.vtp".into())]);
    assert_eq!(collection.matches("<DataSet").count(), 2);
    assert!(collection.contains("timestep=\"0.01\" file=\"b.vtp\""));
}

#[test]
fn lammps_dump_round_trips() {
    let mut snap = snapshot();
    snap.particles[1].pos_lo = [3.1e-12, -2.5e-12];
    let text = format!(
        "{}{}",
        lammps_frame(&snap, 0.01, 0.01),
        lammps_frame(&snap, 0.01, 0.01)
    );
    let frames = read_lammps(&text).unwrap();
    assert_eq!(frames.len(), 2);
    let (step, back) = &frames[0];
    assert_eq!(*step, 42);
    for (a, b) in snap.particles.iter().zip(back) {
        assert_eq!(a.centre(), b.centre(), "centres round-trip exactly");
        assert_eq!(
            (a.vel, a.radius, a.omega, a.species),
            (b.vel, b.radius, b.omega, b.species)
        );
    }
}

#[test]
fn a_run_renders_frames_animation_plot_and_exports() {
    let dir = std::env::temp_dir().join(format!("vibrobed-render-{}", std::process::id()));
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/mixture-a.toml");
    let mut model = vibrobed::app::run::prepare(&path, Some(0.004)).unwrap();
    model.scenario.settle.max_time = 0.01;
    model.scenario.output.snapshot_interval = 2e-3;
    let opts = vibrobed::app::run::RunOptions {
        backend: vibrobed::sim::backend::Backend::Cpu,
        ..vibrobed::app::run::RunOptions::new(dir.clone())
    };
    vibrobed::app::run::run(model, &opts).unwrap();
    let render = vibrobed::io::export::RenderOptions {
        scale: 0.0,
        overlay: vibrobed::io::render::Overlay::Pressure,
        arrows: true,
        trail: 5,
        average: 2,
        backend: vibrobed::sim::backend::Backend::Cpu,
    };
    let n = vibrobed::io::export::render(&dir, &render).unwrap();
    assert_eq!(n, 3, "snapshots at 0, 2 and 4 ms");
    let frame = image::open(dir.join("frames/frame-000002.png")).unwrap();
    let model = vibrobed::io::export::run_model(&dir).unwrap();
    let want = vibrobed::io::render::Scene {
        overlay: vibrobed::io::render::Overlay::Pressure,
        arrows: true,
        ..vibrobed::io::export::scene(&model, vibrobed::io::export::frame_scale(&model))
    }
    .size();
    assert_eq!(
        (frame.width(), frame.height()),
        want,
        "the default scale's frame"
    );
    let gif = image::codecs::gif::GifDecoder::new(std::io::BufReader::new(
        std::fs::File::open(dir.join("animation.gif")).unwrap(),
    ))
    .unwrap();
    use image::AnimationDecoder;
    assert_eq!(gif.into_frames().count(), 3);
    // the series plot: its stated size (three panels with air), not blank, and its SVG twin
    // with the axes' labels as text
    let plot = image::open(dir.join("series.png")).unwrap().to_rgb8();
    let (w, h) = vibrobed::io::export::plots::SERIES_SIZE;
    assert_eq!((plot.width(), plot.height()), (w, 3 * h));
    // each panel holds its curve (the series' red)
    for k in 0..3 {
        let red = (k * h..(k + 1) * h)
            .flat_map(|y| (0..w).map(move |x| (x, y)))
            .filter(|&(x, y)| {
                let [r, g, b] = plot.get_pixel(x, y).0;
                r > 150 && g < 100 && b < 100
            })
            .count();
        println!(
            "series.png {w}×{} px: panel {k} has {red} px of its curve",
            3 * h
        );
        assert!(red > 200, "panel {k} of series.png has no curve ({red} px)");
    }
    let svg = std::fs::read_to_string(dir.join("series.svg")).unwrap();
    assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"));
    // each axis says its unit, Δ its sign, the pressure its reference, t its zero
    for label in [
        "t, s (0: the shaking starts)",
        "Δ (+: heavy above light)",
        "bed height, mm",
        "bottom − top pressure, Pa",
        "mixed",
    ] {
        assert!(svg.contains(label), "series.svg lacks the label {label:?}");
    }
    for ascii in [" um ", "Gamma"] {
        assert!(!svg.contains(ascii), "series.svg spells {ascii:?} (µm, Γ)");
    }
    // windows of two snapshots: 0–2 ms and 4 ms
    assert!(
        dir.join("averaged/average-000001.png").exists()
            && !dir.join("averaged/average-000002.png").exists()
    );
    // the averaged map: its stated size, each species' panel coloured (not blank) in the
    // bar's colours, and its SVG twin with the titles, axes and colour bar as text
    let avg = image::open(dir.join("averaged/average-000000.png"))
        .unwrap()
        .to_rgb8();
    let (aw, ah) = vibrobed::io::export::averages::size(2, 0.025, 0.05);
    assert_eq!((avg.width(), avg.height()), (aw, ah));
    let bar = 150;
    for k in 0..2u32 {
        let panel = (aw - bar) / 2;
        let coloured = (k * panel..(k + 1) * panel)
            .flat_map(|x| (0..ah).map(move |y| (x, y)))
            .filter(|&(x, y)| {
                let [r, g, b] = avg.get_pixel(x, y).0;
                // the ramp's colours: never grey
                r.max(g).max(b) - r.min(g).min(b) > 60
            })
            .count();
        println!("average-000000.png {aw}×{ah} px: panel {k} has {coloured} coloured px");
        assert!(
            coloured > 5000,
            "panel {k} of the averaged map is blank ({coloured} px)"
        );
    }
    let svg = std::fs::read_to_string(dir.join("averaged/average-000000.svg")).unwrap();
    for label in [
        "glass (500 µm)",
        "bronze (500 µm)",
        "x, mm",
        "z above the base, mm",
        "area fraction",
        "Γ = 3.50",
    ] {
        assert!(svg.contains(label), "average-000000.svg lacks {label:?}");
    }
    assert_eq!(vibrobed::io::export::export(&dir).unwrap(), 3);
    for f in [
        "vtk/particles.pvd",
        "vtk/gas.pvd",
        "vtk/particles-000002.vtp",
        "vtk/gas-000002.vti",
        "dump.lammpstrj",
    ] {
        assert!(dir.join(f).exists(), "{f} missing");
    }
    let dump = read_lammps(&std::fs::read_to_string(dir.join("dump.lammpstrj")).unwrap()).unwrap();
    assert_eq!(dump.len(), 3);
    assert_eq!(dump[2].1.len(), 1000);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn report_judges_each_phenomenon_of_a_case_with_its_vacuum_twin() {
    let cases = std::env::temp_dir().join(format!("vibrobed-report-{}", std::process::id()));
    // two seeds with air (the scenario's and seed 2), one in vacuum; 0.07 s is three base
    // cycles at 45 Hz, the least the analysis needs
    for (name, folder, seed) in [
        ("mixture-c-200-45hz-g2.25", "mixture-c-200-45hz-g2.25", None),
        (
            "mixture-c-200-45hz-g2.25",
            "mixture-c-200-45hz-g2.25.seed2",
            Some(2),
        ),
        (
            "mixture-c-200-45hz-g2.25-vacuum",
            "mixture-c-200-45hz-g2.25-vacuum",
            None,
        ),
    ] {
        let path =
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("scenarios/{name}.toml"));
        let mut model = vibrobed::app::run::prepare(&path, Some(0.07)).unwrap();
        model.scenario.settle.max_time = 0.01;
        if let Some(k) = seed {
            model.scenario.seed = k;
        }
        let opts = vibrobed::app::run::RunOptions {
            backend: vibrobed::sim::backend::Backend::Cpu,
            ..vibrobed::app::run::RunOptions::new(cases.join(folder))
        };
        vibrobed::app::run::run(model, &opts).unwrap();
    }
    let out = cases.join("doc/results.md");
    assert_eq!(vibrobed::app::report::report(&cases, &out).unwrap(), 1);
    let md = std::fs::read_to_string(&out).unwrap();
    println!("{md}");
    let row = md
        .lines()
        .find(|l| l.starts_with("| [mixture-c-200-45hz-g2.25]"))
        .expect("the case's row");
    // the seed's one phenomenon here, its figure over two seeds with air and one in vacuum
    assert!(
        row.contains("| 2, 1 | 0.07 s | heavy on top | bronze clearly on top |")
            && row.contains("| > 0.05 |")
            && row.contains("(2) | **"),
        "{row}"
    );
    // the verdict follows from the two seeds' Δ̄ as the rule states
    let delta = |dir: &str| -> f64 {
        let j: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(cases.join(dir).join("analysis.json")).unwrap(),
        )
        .unwrap();
        j["segregation"]["mean_second_half"].as_f64().unwrap()
    };
    let v = [
        delta("mixture-c-200-45hz-g2.25"),
        delta("mixture-c-200-45hz-g2.25.seed2"),
    ];
    let st = vibrobed::app::report::judge::Stats::of(&v.map(Some)).unwrap();
    // the rule written out here, not read from the code it checks (issue 44): two seeds'
    // mean ± t(1) · s/√2, t(1) = 12.706, against > 0.05
    let mean = 0.5 * (v[0] + v[1]);
    let half = 12.706 * (v[0] - v[1]).abs() / 2f64.sqrt() / 2f64.sqrt();
    let want = if mean - half > 0.05 {
        "agrees"
    } else if mean + half <= 0.05 {
        "differs"
    } else {
        "undecided"
    };
    println!("Δ̄ of the two seeds {v:?}: {mean} ± {half} (95 %) → {want}");
    assert!(row.contains(&format!("**{want}**")), "{row}");
    assert!(row.contains(&st.cell(3)), "{row}");
    assert!(md.contains("## The thresholds and why"), "{md}");
    // the seed shows this case at 0 and 4 s: a 0.07 s run has the first, and says so
    let pics = cases.join("doc/results");
    assert!(pics.join("mixture-c-200-45hz-g2.25-0.png").exists());
    assert!(
        md.contains("the seed's frames at 4 s lie beyond this run"),
        "{md}"
    );
    for p in ["series", "convection", "surface", "gas"] {
        assert!(
            pics.join(format!("mixture-c-200-45hz-g2.25-{p}.png"))
                .exists(),
            "{p} picture"
        );
    }
    // made again with the run folders gone, the report is the same from what it kept of them
    for run in [
        "mixture-c-200-45hz-g2.25",
        "mixture-c-200-45hz-g2.25.seed2",
        "mixture-c-200-45hz-g2.25-vacuum",
    ] {
        assert!(
            pics.join(format!("runs/{run}.json")).is_file(),
            "{run} kept"
        );
        std::fs::remove_dir_all(cases.join(run)).unwrap();
    }
    assert_eq!(vibrobed::app::report::report(&cases, &out).unwrap(), 1);
    let again = std::fs::read_to_string(&out).unwrap();
    assert_eq!(again, md, "the report from its kept records");
    let _ = std::fs::remove_dir_all(&cases);
}
