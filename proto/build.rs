//! Compiles `ckcm/v1/ckcm.proto` with protox (no system protoc) and writes the encoded
//! descriptor set next to the generated code, for server reflection.

use std::path::PathBuf;

use prost::Message;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    println!("cargo:rerun-if-changed=ckcm");
    let fds = protox::compile(["ckcm/v1/ckcm.proto"], ["."])?;
    let out = PathBuf::from(std::env::var("OUT_DIR")?);
    std::fs::write(out.join("ckcm_v1_descriptor.bin"), fds.encode_to_vec())?;
    tonic_prost_build::configure().compile_fds(fds)?;
    Ok(())
}
