//! Compiles `ckcm/v1/ckcm.proto` with protox (no system protoc) and writes the encoded
//! descriptor set next to the generated code, for server reflection. The services use
//! `ckcm_proto::codec::CheckedCodec`.

use std::path::PathBuf;

use prost::Message;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    println!("cargo:rerun-if-changed=ckcm");
    let fds = protox::compile(["ckcm/v1/ckcm.proto"], ["."])?;
    let out = PathBuf::from(std::env::var("OUT_DIR")?);
    std::fs::write(out.join("ckcm_v1_descriptor.bin"), fds.encode_to_vec())?;
    // Every generated client and server decodes with the crate's codec (bad bytes are
    // INVALID_ARGUMENT); the path is resolved inside `ckcm_proto::v1`.
    tonic_prost_build::configure()
        .codec_path("crate::codec::CheckedCodec")
        .compile_fds(fds)?;
    Ok(())
}
