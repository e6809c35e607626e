//! `paper --out` and `plot`: five figures, as SVG and PNG, checked by their content.

use std::path::PathBuf;

use crate::{ctl, json_of, start};

/// The files a command says it wrote: `wrote PATH (W × H px)` lines.
fn stated_files(text: &str) -> Vec<(PathBuf, u32, u32)> {
    text.lines()
        .filter_map(|l| {
            let rest = l.strip_prefix("wrote ")?;
            let (path, size) = rest.rsplit_once(" (")?;
            let (w, h) = size.strip_suffix(" px)")?.split_once(" × ")?;
            Some((PathBuf::from(path), w.parse().ok()?, h.parse().ok()?))
        })
        .collect()
}

/// The paper's law colours as the figures draw them (legend swatches are solid).
const LAW_COLOURS: [[u8; 3]; 5] = [
    [214, 39, 40],
    [255, 127, 14],
    [44, 160, 44],
    [31, 119, 180],
    [148, 103, 189],
];

/// Ten files, five SVG that parse as XML with the stated size and the laws' names, five
/// PNG with a valid header, the stated size, and the laws' colours in their pixels.
fn check_figures(files: &[(PathBuf, u32, u32)], labels: &[&str]) {
    assert_eq!(files.len(), 10, "{files:?}");
    let stems: Vec<String> = files
        .iter()
        .map(|(p, _, _)| p.file_name().unwrap().to_string_lossy().into_owned())
        .collect();
    for figure in 5..=9 {
        for ext in ["svg", "png"] {
            assert_eq!(
                stems
                    .iter()
                    .filter(|s| s.starts_with(&format!("fig{figure}_")) && s.ends_with(ext))
                    .count(),
                1,
                "fig{figure} .{ext} in {stems:?}"
            );
        }
    }
    for (path, w, h) in files {
        let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        assert!(
            bytes.len() > 10_000,
            "{} is {} bytes",
            path.display(),
            bytes.len()
        );
        if path.extension().unwrap() == "svg" {
            let text = String::from_utf8(bytes).expect("SVG is UTF-8");
            let doc = roxmltree::Document::parse(&text)
                .unwrap_or_else(|e| panic!("{} is not XML: {e}", path.display()));
            let root = doc.root_element();
            assert_eq!(root.tag_name().name(), "svg");
            assert_eq!(root.attribute("width"), Some(w.to_string().as_str()));
            assert_eq!(root.attribute("height"), Some(h.to_string().as_str()));
            let texts: String = doc
                .descendants()
                .filter_map(|n| n.text())
                .collect::<Vec<_>>()
                .join("|");
            for label in labels {
                assert!(texts.contains(label), "{}: no `{label}`", path.display());
            }
            assert!(texts.contains("(mm)") || texts.contains("(N)"), "no unit");
        } else {
            assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "{}", path.display());
            assert_eq!(&bytes[12..16], b"IHDR");
            let width = u32::from_be_bytes(bytes[16..20].try_into().unwrap());
            let height = u32::from_be_bytes(bytes[20..24].try_into().unwrap());
            assert_eq!((width, height), (*w, *h), "{}", path.display());
            let img = image::load_from_memory(&bytes).unwrap().to_rgb8();
            assert_eq!(img.dimensions(), (*w, *h));
            let fig8 = path.to_string_lossy().contains("fig8");
            for (i, c) in LAW_COLOURS.iter().enumerate().take(labels.len()) {
                // LINEAR has no estimator, so Figure 8 has no line of it.
                if fig8 && labels[i] == "LINEAR" {
                    continue;
                }
                let n = img.pixels().filter(|p| p.0 == *c).count();
                assert!(
                    n > 100,
                    "{}: colour {c:?} of {} on {n} pixels",
                    path.display(),
                    labels[i]
                );
            }
        }
    }
}

const LABELS: [&str; 5] = [
    "LINEAR",
    "TDE-LINEAR",
    "Syn-TDE-LINEAR",
    "Syn-TDE-SMC",
    "Syn-TDE-NFTSMC",
];

#[test]
fn paper_out_and_plot_write_the_five_figures_as_svg_and_png() {
    let d = start("figures");
    let out_dir = d.dir().join("figures");
    let out = ctl(
        &d.url(),
        &[
            "paper",
            "--duration",
            "1",
            "--out",
            out_dir.to_str().unwrap(),
        ],
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(String::from_utf8_lossy(&out.stdout).contains("Table 3"));
    let files = stated_files(&String::from_utf8_lossy(&out.stderr));
    check_figures(&files, &LABELS);
    assert!(files.iter().all(|(p, _, _)| p.starts_with(&out_dir)));

    // The same figures from the recordings, through `plot`, as JSON.
    let runs = json_of(&ctl(&d.url(), &["--output", "json", "runs", "list"]));
    let ids: Vec<&str> = runs["runs"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["id"].as_str().unwrap())
        .collect();
    let plot_dir = d.dir().join("plot");
    let mut args = vec!["--output", "json", "plot"];
    args.extend(&ids);
    args.extend(["--out", plot_dir.to_str().unwrap()]);
    let listed = json_of(&ctl(&d.url(), &args));
    let files: Vec<(PathBuf, u32, u32)> = listed["files"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| {
            (
                PathBuf::from(f["path"].as_str().unwrap()),
                f["width"].as_u64().unwrap() as u32,
                f["height"].as_u64().unwrap() as u32,
            )
        })
        .collect();
    check_figures(&files, &LABELS);

    // One run: its law is the only line.
    let single = ctl(
        &d.url(),
        &[
            "plot",
            ids[4],
            "--out",
            d.dir().join("one").to_str().unwrap(),
        ],
    );
    assert!(
        single.status.success(),
        "{}",
        String::from_utf8_lossy(&single.stderr)
    );
    check_figures(
        &stated_files(&String::from_utf8_lossy(&single.stdout)),
        &["Syn-TDE-NFTSMC"],
    );
    let missing = ctl(
        &d.url(),
        &["plot", "run-404", "--out", plot_dir.to_str().unwrap()],
    );
    assert_eq!(missing.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&missing.stderr).contains("NOT_FOUND"));
    let usage = ctl(&d.url(), &["plot", ids[0]]);
    assert_eq!(usage.status.code(), Some(2), "--out is required");
}
