//! Compiles the `ckcm.v1` package, `ckcm/v1/*.proto` (one file a service, and
//! `ckcm.proto`, which imports them all), with protox (no system protoc) and writes the
//! encoded descriptor set, every file of the package in it, next to the generated code,
//! for server reflection and the recordings' `ckcm.v1.Sample` schema. The services use
//! `ckcm_proto::codec::CheckedCodec`.

use std::path::PathBuf;

use prost::Message;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    println!("cargo:rerun-if-changed=ckcm");
    // Every file of the package, in a fixed order (the descriptor set is deterministic).
    let mut files: Vec<PathBuf> = std::fs::read_dir("ckcm/v1")?
        .map(|e| e.map(|e| e.path()))
        .collect::<Result<_, _>>()?;
    files.retain(|p| p.extension().is_some_and(|e| e == "proto"));
    files.sort();
    let fds = protox::compile(&files, ["."])?;
    let out = PathBuf::from(std::env::var("OUT_DIR")?);
    std::fs::write(out.join("ckcm_v1_descriptor.bin"), fds.encode_to_vec())?;
    // Every generated client and server decodes with the crate's codec (bad bytes are
    // INVALID_ARGUMENT); the path is resolved inside `ckcm_proto::v1`.
    tonic_prost_build::configure()
        .codec_path("crate::codec::CheckedCodec")
        .compile_fds(fds)?;
    Ok(())
}
