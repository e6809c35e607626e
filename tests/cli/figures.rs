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
            for label in labels {
                // LINEAR has no estimator, so Figure 8 has no line of it.
                if fig8 && *label == "LINEAR" {
                    continue;
                }
                // Each law in its own colour, whichever runs are drawn.
                let law = LABELS.iter().position(|l| l == label).unwrap();
                let c = &LAW_COLOURS[law];
                let n = img.pixels().filter(|p| p.0 == *c).count();
                assert!(
                    n > 100,
                    "{}: colour {c:?} of {} on {n} pixels",
                    path.display(),
                    label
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

/// The data lines of an SVG figure (not black: the mesh and axes are), by stroke, in the
/// order drawn; and every text.
fn svg_lines_and_texts(path: &std::path::Path) -> (Vec<String>, Vec<String>) {
    let text = std::fs::read_to_string(path).unwrap();
    let doc = roxmltree::Document::parse(&text).unwrap();
    let strokes = doc
        .descendants()
        .filter(|n| n.has_tag_name("polyline"))
        .filter_map(|n| n.attribute("stroke"))
        .filter(|s| *s != "#000000")
        .map(str::to_owned)
        .collect();
    let texts = doc
        .descendants()
        .filter(|n| n.has_tag_name("text"))
        .filter_map(|n| n.text())
        .map(|t| t.trim().to_owned())
        .collect();
    (strokes, texts)
}

/// Colours follow the law, not the order the runs are given in: LINEAR red, the
/// proposed Syn-TDE-NFTSMC purple and drawn last, on top; legends in the paper's order;
/// no tick reads `-0.000`.
#[test]
fn plot_colours_by_law_draws_the_proposed_law_on_top_and_has_no_negative_zero() {
    let d = start("figures-by-law");
    let url = d.url();
    let mut runs = Vec::new();
    for law in ["syn-tde-nftsmc", "linear"] {
        let c = crate::json(&url, &["controllers", "create", "--law", law]);
        let ctl_id = c["id"].as_str().unwrap();
        let run = crate::json(
            &url,
            &["runs", "start", "--controller", ctl_id, "--duration", "0.5"],
        );
        let id = run["id"].as_str().unwrap().to_owned();
        crate::json(&url, &["runs", "wait", &id]);
        runs.push(id);
    }
    const RED: &str = "#D62728";
    const PURPLE: &str = "#9467BD";
    // The proposed law's run named first.
    let dir = d.dir().join("by-law");
    let out = ctl(
        &url,
        &["plot", &runs[0], &runs[1], "--out", dir.to_str().unwrap()],
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for (stem, panels) in [
        ("fig5_xy_path", 1),
        ("fig6_tracking_errors", 2),
        ("fig9_control_forces", 2),
    ] {
        let (strokes, texts) = svg_lines_and_texts(&dir.join(format!("{stem}.svg")));
        let expected: Vec<&str> = (0..panels).flat_map(|_| [RED, PURPLE]).collect();
        assert_eq!(strokes, expected, "{stem}: lines in drawing order");
        let legend: Vec<&str> = texts
            .iter()
            .map(String::as_str)
            .filter(|t| *t == "LINEAR" || *t == "Syn-TDE-NFTSMC")
            .collect();
        assert_eq!(
            legend,
            (0..panels)
                .flat_map(|_| ["LINEAR", "Syn-TDE-NFTSMC"])
                .collect::<Vec<_>>(),
            "{stem}"
        );
        let zeros: Vec<&String> = texts
            .iter()
            .filter(|t| t.starts_with('-') && t[1..].parse::<f64>() == Ok(0.0))
            .collect();
        assert!(zeros.is_empty(), "{stem}: {zeros:?}");
        if stem == "fig6_tracking_errors" {
            assert!(texts.iter().any(|t| t == "0.000"), "{stem}: {texts:?}");
        }
    }
    // Alone, the proposed law is still purple.
    let alone = d.dir().join("alone");
    let out = ctl(&url, &["plot", &runs[0], "--out", alone.to_str().unwrap()]);
    assert!(out.status.success());
    let (strokes, _) = svg_lines_and_texts(&alone.join("fig6_tracking_errors.svg"));
    assert_eq!(strokes, [PURPLE, PURPLE]);
}
