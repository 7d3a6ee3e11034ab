//! What the firmware tests (`tests/firmware.rs`) and the device-loop tests
//! (`tests/device_loop.rs`) share: where the Cortex-M4 image's workspace
//! is, whether QEMU is installed, and how the image is built.

use std::path::{Path, PathBuf};
use std::process::Command;

/// `tests/firmware`, the image's own workspace.
pub(crate) fn firmware_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/firmware")
}

/// Whether `qemu-system-arm` runs here.
pub(crate) fn have_qemu() -> bool {
    Command::new("qemu-system-arm")
        .arg("--version")
        .output()
        .is_ok_and(|o| o.status.success())
}

/// `cargo build --release --quiet` in [`firmware_dir`] with `args` (the
/// binary, features, a target directory), without the host build's
/// `RUSTFLAGS`, target directory and target, which are not the image's.
///
/// # Panics
/// When the build fails, with cargo's stderr: the tests cannot run without
/// the image.
pub(crate) fn build_firmware(args: &[&str]) {
    let build = Command::new(env!("CARGO"))
        .args(["build", "--release", "--quiet"])
        .args(args)
        .current_dir(firmware_dir())
        .env_remove("RUSTFLAGS")
        .env_remove("CARGO_TARGET_DIR")
        .env_remove("CARGO_BUILD_TARGET")
        .output()
        .expect("cargo runs");
    assert!(
        build.status.success(),
        "firmware build ({}) failed:\n{}",
        args.join(" "),
        String::from_utf8_lossy(&build.stderr)
    );
}
