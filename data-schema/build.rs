//! Compiles `proto/pucker/trajectory/v1/trajectory.proto` with protox (no `protoc` binary):
//! prost generates the Rust types, and the encoded FileDescriptorSet (without source info) is
//! stored in `OUT_DIR/trajectory_fds.bin`, to be embedded as the MCAP schema of every channel.
//! It also records the git revision of the checkout (`PUCKER_GIT_REVISION`, read by
//! [`crate::GIT_REVISION`]) for the binaries' `--version`: `git rev-parse` here, or the variable
//! `PUCKER_GIT_REVISION` given to the build, else `unknown` (no git, or not a checkout).

use std::{env, error::Error, fs, path::PathBuf, process::Command};

use prost::Message;

const PROTO: &str = "pucker/trajectory/v1/trajectory.proto";

/// Output of `git ARGS` in this crate's folder, trimmed; `None` without git or outside a checkout.
fn git(args: &[&str]) -> Option<String> {
    let out = Command::new("git").args(args).current_dir(env::var_os("CARGO_MANIFEST_DIR")?).output().ok()?;
    let text = String::from_utf8(out.stdout).ok()?;
    (out.status.success() && !text.trim().is_empty()).then(|| text.trim().to_string())
}

/// The revision for `--version`, and the files whose change means a new one.
fn git_revision() -> String {
    println!("cargo:rerun-if-env-changed=PUCKER_GIT_REVISION");
    if let Ok(given) = env::var("PUCKER_GIT_REVISION") {
        return given;
    }
    let Some(revision) = git(&["rev-parse", "--short=12", "HEAD"]) else { return "unknown".into() };
    // HEAD names the branch; the branch's ref (or packed-refs) names the commit.
    for path in [git(&["rev-parse", "--git-path", "HEAD"]), git(&["rev-parse", "--git-path", "packed-refs"])]
        .into_iter()
        .chain([git(&["symbolic-ref", "-q", "HEAD"]).and_then(|r| git(&["rev-parse", "--git-path", &r]))])
        .flatten()
    {
        let path = PathBuf::from(path);
        let path = if path.is_relative() { PathBuf::from(env::var_os("CARGO_MANIFEST_DIR").unwrap_or_default()).join(path) } else { path };
        if path.exists() {
            println!("cargo:rerun-if-changed={}", path.display());
        }
    }
    revision
}

fn main() -> Result<(), Box<dyn Error>> {
    println!("cargo:rerun-if-changed=proto/{PROTO}");
    println!("cargo:rustc-env=PUCKER_GIT_REVISION={}", git_revision());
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
