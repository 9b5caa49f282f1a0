//! End-to-end tests of `rmp-cli plot` (and of `reduce --format parquet`
//! feeding it) through the built binary.

mod common;

use std::collections::HashSet;
use std::path::Path;

use common::*;

/// `reduce` of the demo log to `name` (format from its extension, or `extra`).
fn reduce_demo(dir: &Path, name: &str, extra: &[&str]) -> std::path::PathBuf {
    let out = dir.join(name);
    let log = demo();
    let mut args: Vec<&std::ffi::OsStr> = vec![
        "reduce".as_ref(),
        log.as_os_str(),
        "-q".as_ref(),
        "-o".as_ref(),
        out.as_os_str(),
    ];
    args.extend(extra.iter().map(std::ffi::OsStr::new));
    let o = run_path(&args);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    out
}

fn plot(input: &Path, picture: &Path) -> std::process::Output {
    run_path(&["plot".as_ref(), input.as_os_str(), "-o".as_ref(), picture.as_os_str()])
}

/// Decodes a PNG: (width, height, RGB pixels).
fn decode_png(path: &Path) -> (u32, u32, Vec<[u8; 3]>) {
    let bytes = std::fs::read(path).unwrap();
    assert!(bytes.starts_with(b"\x89PNG\r\n\x1a\n"), "PNG signature");
    let mut reader = png::Decoder::new(std::io::Cursor::new(bytes)).read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size().unwrap()];
    let info = reader.next_frame(&mut buf).unwrap();
    assert_eq!(
        (info.color_type, info.bit_depth),
        (png::ColorType::Rgb, png::BitDepth::Eight)
    );
    let pixels = buf[..info.buffer_size()]
        .chunks_exact(3)
        .map(|p| [p[0], p[1], p[2]])
        .collect();
    (info.width, info.height, pixels)
}

/// The demo reduced to MCAP, CSV and Parquet plots to a PNG that decodes at
/// its size with lines of every series' colour (not a blank canvas), and to
/// an SVG that parses with polylines and the panels' text. The three inputs
/// give the same picture (they hold the same values).
#[test]
fn plots_every_output_format() {
    let dir = tempfile::tempdir().unwrap();
    let inputs = [
        reduce_demo(dir.path(), "demo.rmp.mcap", &[]),
        reduce_demo(dir.path(), "demo.rmp.csv", &[]),
        reduce_demo(dir.path(), "demo_parquet", &["--format", "parquet"]),
    ];
    assert!(
        std::fs::read(&inputs[2]).unwrap().starts_with(b"PAR1"),
        "--format parquet wrote Parquet"
    );
    let by_extension = reduce_demo(dir.path(), "demo.parquet", &[]);
    assert_eq!(
        std::fs::read(&by_extension).unwrap(),
        std::fs::read(&inputs[2]).unwrap()
    );
    let mut pictures = Vec::new();
    for input in &inputs {
        let png_path = dir
            .path()
            .join(format!("{}.png", input.file_name().unwrap().to_string_lossy()));
        let o = plot(input, &png_path);
        assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
        let (w, h, pixels) = decode_png(&png_path);
        assert_eq!((w, h), (1600, 1000));
        let colours: HashSet<[u8; 3]> = pixels.iter().copied().collect();
        assert!(colours.len() > 50, "{} colours", colours.len());
        let white = pixels.iter().filter(|p| **p == [255, 255, 255]).count();
        let ink = pixels.len() - white;
        assert!(
            ink > pixels.len() / 50 && white > pixels.len() / 2,
            "{ink} non-white pixels"
        );
        // the CoM (blue) and CoP (red) tracks, the leg (purple), |k_G| (brown)
        for colour in [[31, 119, 180], [214, 39, 40], [148, 103, 189], [140, 86, 75]] {
            let n = pixels.iter().filter(|p| **p == colour).count();
            assert!(n > 500, "{n} pixels of {colour:?}");
        }
        pictures.push(pixels);

        let svg_path = dir
            .path()
            .join(format!("{}.svg", input.file_name().unwrap().to_string_lossy()));
        let o = plot(input, &svg_path);
        assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
        let text = std::fs::read_to_string(&svg_path).unwrap();
        let doc = roxmltree::Document::parse(&text).expect("the SVG parses");
        assert_eq!(doc.root_element().tag_name().name(), "svg");
        let lines = doc
            .descendants()
            .filter(|n| matches!(n.tag_name().name(), "polyline" | "path"))
            .count();
        assert!(lines >= 6, "{lines} polylines");
        let texts: String = doc.descendants().filter_map(|n| n.text()).collect();
        for label in [
            "Ground tracks",
            "x (m)",
            "leg length (m)",
            "tilt (rad)",
            "semi-axes (m)",
            "|k_G| (kg m²/s)",
        ] {
            assert!(texts.contains(label), "no '{label}' in the SVG");
        }
    }
    // below the title (which names the file, and the robot when the format
    // keeps provenance), the same values give the same pixels
    let body = |p: &Vec<[u8; 3]>| p[1600 * 60..].to_vec();
    assert!(body(&pictures[0]) == body(&pictures[1]), "MCAP and CSV plot alike");
    assert!(body(&pictures[0]) == body(&pictures[2]), "MCAP and Parquet plot alike");
}

/// What is not an rmp output (or a cut Parquet file) is refused with a
/// message naming the file, and no picture is left behind; an MCAP output
/// cut short plots what was read, with a warning and exit code 3.
#[test]
fn bad_inputs_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let picture = dir.path().join("rmp.png");
    let text = dir.path().join("notes.csv");
    std::fs::write(&text, "a,b\n1,2\n").unwrap();
    let other_csv = dir.path().join("other.csv");
    std::fs::write(&other_csv, "timestamp_sec,timestamp_nsec,com_x\n1,2,3\n").unwrap();
    // a Parquet output and an MCAP output cut short
    let parquet = reduce_demo(dir.path(), "demo.rmp.parquet", &[]);
    let cut_parquet = dir.path().join("cut.parquet");
    std::fs::write(&cut_parquet, &std::fs::read(&parquet).unwrap()[..5000]).unwrap();
    let cases: [(&Path, &str); 5] = [
        (&cut_parquet, "is not an rmp output"),
        (&text, "is not an rmp output"),
        (&other_csv, "no column 'com_y'"),
        (&demo(), "has no /rmp/state messages"),
        (&dir.path().join("missing.mcap"), "cannot open"),
    ];
    for (input, message) in cases {
        let o = plot(input, &picture);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(1), "{}: {err}", input.display());
        assert!(
            err.contains(message) && err.starts_with("error: "),
            "{}: {err}",
            input.display()
        );
        assert!(!err.contains("panicked"), "{err}");
        assert!(!picture.exists());
    }
    let mcap = reduce_demo(dir.path(), "demo.rmp.mcap", &[]);
    let bytes = std::fs::read(&mcap).unwrap();
    let cut_mcap = dir.path().join("cut.mcap");
    std::fs::write(&cut_mcap, &bytes[..bytes.len() * 2 / 3]).unwrap();
    let o = plot(&cut_mcap, &picture);
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    assert!(stderr(&o).contains("warning: ") && picture.exists(), "{}", stderr(&o));
    let out = reduce_demo(dir.path(), "demo.rmp.csv", &[]);
    let o = plot(&out, &dir.path().join("rmp.jpg"));
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains(".png or .svg"), "{}", stderr(&o));
}
