//! deploy/foxglove/ckcm-layout.json is a Foxglove layout (the structure the app's
//! layout import reads: `configById` of panels named `Type!id`, a `layout` tree of
//! row/column splits whose leaves are exactly those panels, and each panel's own keys)
//! over topics a recording has or the live view advertises, and every plotted message
//! path names a real `ckcm.v1.Sample` field per the API's descriptor set.

use std::collections::{BTreeMap, BTreeSet};

use ckcm_server::foxglove::{FRAME_ID, leaf, view_topic};
use ckcm_server::recorder::{EVENTS_TOPIC, SAMPLES_TOPIC};
use prost::Message as _;
use prost_types::field_descriptor_proto::{Label, Type};
use serde_json::Value;

/// The layout as shipped.
pub const LAYOUT: &str = include_str!("../../deploy/foxglove/ckcm-layout.json");

/// The panel types the layout may use, and the math modifiers of Foxglove's message
/// path syntax a plot may apply.
const PANEL_TYPES: [&str; 3] = ["Plot", "3D", "RawMessages"];
const MATH_MODIFIERS: [&str; 5] = ["negative", "abs", "sqrt", "round", "sign"];

/// The layout's panels by id, and its tree, after the structural checks.
pub fn parse() -> (BTreeMap<String, Value>, Value) {
    let doc: Value = serde_json::from_str(LAYOUT).expect("the layout is JSON");
    let top = doc.as_object().expect("a layout is an object");
    for key in [
        "configById",
        "layout",
        "globalVariables",
        "userNodes",
        "playbackConfig",
    ] {
        assert!(top.contains_key(key), "the layout has no `{key}`");
    }
    for key in top.keys() {
        assert!(
            [
                "configById",
                "layout",
                "globalVariables",
                "userNodes",
                "playbackConfig"
            ]
            .contains(&key.as_str()),
            "unknown top-level key `{key}`"
        );
    }
    assert!(doc["globalVariables"].is_object() && doc["userNodes"].is_object());
    assert!(
        doc["playbackConfig"]["speed"]
            .as_f64()
            .is_some_and(|s| s > 0.0)
    );
    let panels: BTreeMap<String, Value> = doc["configById"]
        .as_object()
        .expect("configById is an object")
        .iter()
        .map(|(k, v)| (k.clone(), v.clone()))
        .collect();
    for (id, config) in &panels {
        let (kind, name) = id
            .split_once('!')
            .unwrap_or_else(|| panic!("panel id `{id}` is not Type!id"));
        assert!(
            PANEL_TYPES.contains(&kind),
            "panel `{id}`: unknown type `{kind}`"
        );
        assert!(!name.is_empty(), "panel `{id}` has an empty id");
        assert!(
            config.is_object(),
            "panel `{id}`: its config is not an object"
        );
    }
    let mut leaves = Vec::new();
    tree_leaves(&doc["layout"], &mut leaves);
    let used: BTreeSet<&str> = leaves.iter().map(String::as_str).collect();
    assert_eq!(
        used.len(),
        leaves.len(),
        "a panel is placed twice: {leaves:?}"
    );
    let declared: BTreeSet<&str> = panels.keys().map(String::as_str).collect();
    assert_eq!(used, declared, "the tree's panels and configById differ");
    (panels, doc["layout"].clone())
}

/// The panel ids of a layout tree, checking each split.
fn tree_leaves(node: &Value, out: &mut Vec<String>) {
    match node {
        Value::String(id) => out.push(id.clone()),
        Value::Object(split) => {
            for key in split.keys() {
                assert!(
                    ["first", "second", "direction", "splitPercentage"].contains(&key.as_str()),
                    "a split has an unknown key `{key}`"
                );
            }
            let direction = split["direction"].as_str();
            assert!(
                matches!(direction, Some("row" | "column")),
                "a split's direction is {direction:?}"
            );
            if let Some(p) = split.get("splitPercentage") {
                let p = p.as_f64().expect("splitPercentage is a number");
                assert!(p > 0.0 && p < 100.0, "splitPercentage {p}");
            }
            tree_leaves(&split["first"], out);
            tree_leaves(&split["second"], out);
        }
        other => panic!("a layout node is neither a panel id nor a split: {other}"),
    }
}

/// A plotted message path split into topic, field, joint index and modifiers:
/// `/samples.estimation_error_n[1].@negative`.
#[derive(Debug, PartialEq)]
pub struct MessagePath {
    pub topic: String,
    pub field: String,
    pub index: Option<usize>,
    pub modifiers: Vec<String>,
}

pub fn message_path(path: &str) -> MessagePath {
    let (topic, rest) = path
        .split_once('.')
        .unwrap_or_else(|| panic!("`{path}` has no field"));
    let mut parts = rest.split('.');
    let head = parts.next().unwrap();
    let (field, index) = match head.split_once('[') {
        Some((field, index)) => {
            let index = index
                .strip_suffix(']')
                .and_then(|i| i.parse().ok())
                .unwrap_or_else(|| panic!("`{path}`: bad index"));
            (field.to_owned(), Some(index))
        }
        None => (head.to_owned(), None),
    };
    let modifiers = parts
        .map(|m| {
            m.strip_prefix('@')
                .unwrap_or_else(|| panic!("`{path}`: `{m}` is a nested field, not a modifier"))
                .to_owned()
        })
        .collect();
    MessagePath {
        topic: topic.to_owned(),
        field,
        index,
        modifiers,
    }
}

/// Every topic the layout reads.
pub fn topics() -> BTreeSet<String> {
    let (panels, _) = parse();
    let mut topics = BTreeSet::new();
    for (id, config) in &panels {
        match id.split_once('!').unwrap().0 {
            "Plot" => {
                for p in config["paths"].as_array().unwrap() {
                    topics.insert(message_path(p["value"].as_str().unwrap()).topic);
                }
            }
            "3D" => topics.extend(config["topics"].as_object().unwrap().keys().cloned()),
            "RawMessages" => {
                let path = config["topicPath"].as_str().unwrap();
                topics.insert(path.split('.').next().unwrap().to_owned());
            }
            _ => unreachable!("checked in parse"),
        }
    }
    topics
}

/// The fields of `ckcm.v1.Sample` as the descriptor set gives them: name → (repeated,
/// double).
fn sample_fields() -> BTreeMap<String, (bool, bool)> {
    let set = prost_types::FileDescriptorSet::decode(ckcm_proto::FILE_DESCRIPTOR_SET)
        .expect("the API's descriptor set decodes");
    let sample = set
        .file
        .iter()
        .filter(|f| f.package() == "ckcm.v1")
        .flat_map(|f| f.message_type.iter())
        .find(|m| m.name() == "Sample")
        .expect("ckcm.v1.Sample is in the descriptor set");
    sample
        .field
        .iter()
        .map(|f| {
            (
                f.name().to_owned(),
                (f.label() == Label::Repeated, f.r#type() == Type::Double),
            )
        })
        .collect()
}

#[test]
fn the_layout_is_a_foxglove_layout_over_the_recordings_topics_and_real_sample_fields() {
    let (panels, _) = parse();
    let fields = sample_fields();
    assert!(fields.contains_key("e_m") && fields.contains_key("estimation_error_n"));
    let mut plotted: BTreeSet<(String, usize, Vec<String>)> = BTreeSet::new();
    for (id, config) in &panels {
        let kind = id.split_once('!').unwrap().0;
        match kind {
            "Plot" => {
                let paths = config["paths"].as_array().expect("a plot has paths");
                assert!(!paths.is_empty(), "{id}: no paths");
                for p in paths {
                    assert_eq!(p["enabled"], Value::Bool(true), "{id}: {p}");
                    let method = p["timestampMethod"].as_str();
                    assert!(
                        matches!(method, Some("receiveTime" | "headerStamp")),
                        "{id}: timestampMethod {method:?}"
                    );
                    let path = message_path(p["value"].as_str().expect("a path value"));
                    assert_eq!(path.topic, SAMPLES_TOPIC, "{id}: plots read the samples");
                    let (repeated, double) = *fields.get(&path.field).unwrap_or_else(|| {
                        panic!("{id}: `{}` is no field of ckcm.v1.Sample", path.field)
                    });
                    assert!(double, "{id}: `{}` is not a number", path.field);
                    let index = path.index.expect("per joint: an index");
                    assert!(repeated && index < 2, "{id}: `{}[{index}]`", path.field);
                    for m in &path.modifiers {
                        assert!(MATH_MODIFIERS.contains(&m.as_str()), "{id}: modifier @{m}");
                    }
                    plotted.insert((path.field, index, path.modifiers));
                }
            }
            "3D" => {
                let topics = config["topics"].as_object().expect("a 3D panel has topics");
                assert_eq!(
                    topics.keys().collect::<Vec<_>>(),
                    [&view_topic(leaf::SCENE)],
                    "{id}: the scene"
                );
                assert_eq!(config["followTf"], FRAME_ID, "{id}: the scene's frame");
                assert!(config["cameraState"]["target"].is_array());
            }
            "RawMessages" => assert_eq!(config["topicPath"], EVENTS_TOPIC, "{id}"),
            _ => unreachable!(),
        }
    }
    // e, e_s, e_c, force and Ĥ − H for both joints; the Sample carries H − Ĥ
    // (estimation_error_n), so Ĥ − H is its negative.
    for field in ["e_m", "e_s_m", "e_c_m", "force_n"] {
        for joint in 0..2 {
            assert!(
                plotted.contains(&(field.into(), joint, vec![])),
                "{field}[{joint}] is not plotted"
            );
        }
    }
    for joint in 0..2 {
        assert!(
            plotted.contains(&("estimation_error_n".into(), joint, vec!["negative".into()])),
            "Ĥ − H of joint {joint} is not plotted"
        );
    }
    // Every topic is a recording's, but the scene, which only the live view has.
    let recording: BTreeSet<String> = [SAMPLES_TOPIC, EVENTS_TOPIC].map(String::from).into();
    let extra: Vec<String> = topics().difference(&recording).cloned().collect();
    assert_eq!(extra, [view_topic(leaf::SCENE)]);
}

#[test]
fn message_paths_split_into_topic_field_index_and_modifiers() {
    assert_eq!(
        message_path("/samples.estimation_error_n[1].@negative"),
        MessagePath {
            topic: "/samples".into(),
            field: "estimation_error_n".into(),
            index: Some(1),
            modifiers: vec!["negative".into()],
        }
    );
    assert_eq!(message_path("/samples.t_s").index, None);
}
