//! Test modules: a two-joint PD law in WebAssembly text with an optional fault injected
//! from a given time on, its broken variants for the compile checks, and the example
//! modules built by examples/custom-laws/build.sh.
#![allow(dead_code)]

use std::collections::BTreeMap;
use std::path::PathBuf;

use ckcm_control::CustomLawParams;

/// What the test law does from `t_fault_s` on.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Fault {
    /// Nothing: a PD law throughout.
    None,
    /// `unreachable`.
    Trap,
    /// An endless loop (runs out of fuel).
    Overrun,
    /// Writes NaN as force[1].
    NanForce,
    /// `memory.grow` past the 1 MiB cap.
    MemoryGrab,
    /// Returns 7 from `ckcm_step`.
    ReturnCode,
    /// Counts to 1,000 in a loop, then returns normally (bounded work).
    Busy,
}

/// How the module is put together (defaults: a valid ABI 1 PD law).
#[derive(Clone, Debug)]
pub struct Shape {
    pub abi_version: i32,
    pub omit_export: Option<&'static str>,
    pub import: bool,
    pub memory_pages: u32,
    pub step_params: &'static str,
    pub fault: Fault,
    pub t_fault_s: f64,
    /// A parameter without default (required), named `gain`, added to kp and kd.
    pub required_param: bool,
    /// Bytes of a custom section (padding, or to make digests differ).
    pub custom_section: Vec<u8>,
}

impl Default for Shape {
    fn default() -> Self {
        Shape {
            abi_version: 1,
            omit_export: None,
            import: false,
            memory_pages: 1,
            step_params: "",
            fault: Fault::None,
            t_fault_s: 0.0,
            required_param: false,
            custom_section: Vec::new(),
        }
    }
}

fn bytes_literal(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("\\{b:02x}")).collect()
}

fn param_entry(name: &str, default: f64, min: f64, max: f64) -> Vec<u8> {
    let mut entry = vec![0u8; 24];
    entry[..name.len()].copy_from_slice(name.as_bytes());
    for v in [default, min, max] {
        entry.extend_from_slice(&v.to_le_bytes());
    }
    entry
}

/// The module's text.
pub fn wat(shape: &Shape) -> String {
    let mut table = param_entry("kp", 770.4, 0.0, 1e9);
    table.extend(param_entry("kd", 20.0, 0.0, 1e9));
    if shape.required_param {
        table.extend(param_entry("gain", f64::NAN, -1.0, 1.0));
    }
    let count = table.len() / 48;
    let export = |name: &str| {
        if shape.omit_export == Some(name) {
            String::new()
        } else {
            format!("(export \"{name}\")")
        }
    };
    let joint = |k: u32| {
        let o = 8 * k;
        format!(
            "(f64.store offset={force} (i32.const 0)
               (f64.add
                 (f64.mul (f64.load offset=784 (i32.const 0))
                          (f64.sub (f64.load offset={qd} (i32.const 0)) (f64.load offset={q} (i32.const 0))))
                 (f64.mul (f64.load offset=792 (i32.const 0))
                          (f64.sub (f64.load offset={qdd} (i32.const 0)) (f64.load offset={qdot} (i32.const 0))))))",
            force = 1040 + o,
            qd = 272 + o,
            q = 16 + o,
            qdd = 400 + o,
            qdot = 144 + o,
        )
    };
    let fault = match shape.fault {
        Fault::None => String::new(),
        Fault::Trap => "unreachable".into(),
        Fault::Overrun => "(loop $forever (br $forever))".into(),
        Fault::NanForce => {
            "(f64.store offset=1048 (i32.const 0) (f64.div (f64.const 0) (f64.const 0)))".into()
        }
        Fault::MemoryGrab => "(drop (memory.grow (i32.const 64)))".into(),
        Fault::ReturnCode => "(return (i32.const 7))".into(),
        Fault::Busy => "(local.set $i (i32.const 0))
            (loop $count
              (local.set $i (i32.add (local.get $i) (i32.const 1)))
              (br_if $count (i32.lt_u (local.get $i) (i32.const 1000))))"
            .into(),
    };
    let import = if shape.import {
        r#"(import "env" "pow" (func $pow (param f64 f64) (result f64)))"#
    } else {
        ""
    };
    format!(
        r#"(module
  {import}
  (memory {mem} {pages})
  (data (i32.const 2048) "{table}")
  (func {abi} (result i32) (i32.const {version}))
  (func {io} (result i32) (i32.const 0))
  (func {count_export} (result i32) (i32.const {count}))
  (func {table_export} (result i32) (i32.const 2048))
  (func {init} (param i32 f64) (result i32) (i32.const 0))
  (func {step} {step_params} (result i32) (local $i i32)
    {j0}
    {j1}
    (if (f64.ge (f64.load offset=0 (i32.const 0)) (f64.const {t_fault}))
      (then {fault}))
    (i32.const 0)))"#,
        mem = export("memory"),
        pages = shape.memory_pages,
        table = bytes_literal(&table),
        abi = export("ckcm_abi_version"),
        version = shape.abi_version,
        io = export("ckcm_io"),
        count_export = export("ckcm_param_count"),
        table_export = export("ckcm_param_table"),
        init = export("ckcm_init"),
        step = export("ckcm_step"),
        step_params = shape.step_params,
        j0 = joint(0),
        j1 = joint(1),
        t_fault = shape.t_fault_s,
    )
}

/// The module's bytes (with its custom section, if any).
pub fn module(shape: &Shape) -> Vec<u8> {
    let mut bytes = wat::parse_str(wat(shape)).expect("test WAT parses");
    if !shape.custom_section.is_empty() {
        let name = b"pad";
        let mut payload = vec![name.len() as u8];
        payload.extend_from_slice(name);
        payload.extend_from_slice(&shape.custom_section);
        bytes.push(0);
        leb128(&mut bytes, payload.len() as u64);
        bytes.extend(payload);
    }
    bytes
}

fn leb128(out: &mut Vec<u8>, mut value: u64) {
    loop {
        let byte = (value & 0x7f) as u8;
        value >>= 7;
        if value == 0 {
            out.push(byte);
            return;
        }
        out.push(byte | 0x80);
    }
}

/// A PD law faulting as `fault` from `t_fault_s` on.
pub fn faulting(fault: Fault, t_fault_s: f64) -> Vec<u8> {
    module(&Shape {
        fault,
        t_fault_s,
        ..Shape::default()
    })
}

/// The custom law parameters naming `sha256` with `params`.
pub fn custom(sha256: &str, params: &[(&str, f64)]) -> CustomLawParams {
    CustomLawParams {
        module_sha256: sha256.to_owned(),
        params: params
            .iter()
            .map(|(k, v)| ((*k).to_owned(), *v))
            .collect::<BTreeMap<_, _>>(),
        fuel_per_tick: None,
    }
}

/// An example module built by examples/custom-laws/build.sh (`pd`, `syn_tde_nftsmc`).
pub fn example(name: &str) -> Vec<u8> {
    let target = std::env::var_os("CARGO_TARGET_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../target"));
    let path = target.join("custom-laws").join(format!("{name}.wasm"));
    std::fs::read(&path).unwrap_or_else(|e| {
        panic!(
            "example module {} missing ({e}): run scripts/test --setup-only \
             (it builds examples/custom-laws with Zig)",
            path.display()
        )
    })
}
