//! Compiles `proto/pucker/trajectory/v1/trajectory.proto` with protox (no `protoc` binary):
//! prost generates the Rust types, and the encoded FileDescriptorSet (without source info) is
//! stored in `OUT_DIR/trajectory_fds.bin`, to be embedded as the MCAP schema of every channel.

use std::{env, error::Error, fs, path::PathBuf};

use prost::Message;

const PROTO: &str = "pucker/trajectory/v1/trajectory.proto";

fn main() -> Result<(), Box<dyn Error>> {
    println!("cargo:rerun-if-changed=proto/{PROTO}");
    let mut compiler = protox::Compiler::new(["proto"])?;
    compiler.include_imports(true).include_source_info(true);
    compiler.open_file(PROTO)?;
    let with_comments = compiler.file_descriptor_set();

    // The embedded copy drops the comments: smaller, and decoders need only the types.
    let mut embedded = with_comments.clone();
    for file in &mut embedded.file {
        file.source_code_info = None;
    }
    let out_dir = PathBuf::from(env::var("OUT_DIR")?);
    fs::write(out_dir.join("trajectory_fds.bin"), embedded.encode_to_vec())?;

    prost_build::Config::new().compile_fds(with_comments)?;
    Ok(())
}
