//! Who may connect: a loop's services belong to the user that runs it. Another user can neither
//! read its states nor answer them (docs/wire-format.md, "Who may connect").

mod common;

use common::{command, one_pair_at_a_time, read_json, stderr, unique_prefix, Scratch};
use std::os::unix::fs::PermissionsExt;
use std::process::Stdio;
use std::time::Duration;

/// The shared-memory and iceoryx2 files of this machine with their modes.
fn iceoryx2_files() -> Vec<(std::path::PathBuf, u32)> {
    let mut files = Vec::new();
    for dir in ["/dev/shm", "/tmp/iceoryx2/services", "/tmp/iceoryx2/nodes"] {
        let Ok(entries) = std::fs::read_dir(dir) else { continue };
        for entry in entries.flatten() {
            if let Ok(meta) = entry.metadata() {
                files.push((entry.path(), meta.permissions().mode() & 0o777));
            }
        }
    }
    files
}

/// iceoryx2's directories opened to other users while it lives, closed again as they were.
struct OpenDirectories(Vec<(std::path::PathBuf, u32)>);

impl OpenDirectories {
    fn new() -> OpenDirectories {
        let dirs = ["/tmp/iceoryx2", "/tmp/iceoryx2/services", "/tmp/iceoryx2/nodes"];
        let modes =
            dirs.iter().map(|d| (d.into(), std::fs::metadata(d).expect("iceoryx2's directories exist").permissions().mode() & 0o7777)).collect();
        for d in dirs {
            std::fs::set_permissions(d, std::fs::Permissions::from_mode(0o777)).unwrap();
        }
        OpenDirectories(modes)
    }
}

impl Drop for OpenDirectories {
    fn drop(&mut self) {
        for (dir, mode) in &self.0 {
            let _ = std::fs::set_permissions(dir, std::fs::Permissions::from_mode(*mode));
        }
    }
}

#[test]
fn another_user_can_neither_read_nor_answer_a_loop() {
    let _pair = one_pair_at_a_time();
    let scratch = Scratch::new("strangers");
    let prefix = unique_prefix("strangers");
    let before: Vec<_> = iceoryx2_files().into_iter().map(|(p, _)| p).collect();
    // A controller waits for its plant on the prefix.
    let controller = command(&[
        "controller",
        "--prefix",
        &prefix,
        "--rt",
        "off",
        "--wait",
        "event",
        "--connect-timeout",
        "3",
        "--json",
        &scratch.arg("controller.json"),
    ])
    .stdout(Stdio::null())
    .stderr(Stdio::piped())
    .spawn()
    .unwrap();
    std::thread::sleep(Duration::from_millis(300));

    // What the loop created is its user's alone: no file of it is writable, and no service
    // data readable, by others.
    let created: Vec<_> = iceoryx2_files().into_iter().filter(|(p, _)| !before.contains(p)).collect();
    assert!(!created.is_empty(), "the controller created no iceoryx2 files");
    for (path, mode) in &created {
        assert_eq!(mode & 0o007, 0, "{} is open to other users (mode {mode:o})", path.display());
    }

    // As the user nobody, a plant on the same prefix cannot open the services. First, that
    // setpriv can switch to nobody at all: otherwise the plant's failure below proves nothing.
    let whoami = std::process::Command::new("setpriv")
        .args(["--reuid", "nobody", "--regid", "nogroup", "--clear-groups", "id", "-un"])
        .output()
        .expect("setpriv runs (util-linux; the tests run as root)");
    assert!(
        whoami.status.success() && String::from_utf8_lossy(&whoami.stdout).trim() == "nobody",
        "precondition missing: setpriv cannot run a command as the user nobody (the tests run as root): {}",
        stderr(&whoami)
    );
    // iceoryx2's own directories are its user's too, which alone would refuse a stranger
    // any node. They are opened to others for the stranger's attempts, so that what refuses
    // it is the loop's own files: a stranger may then make a node (it waits for a peer on a
    // prefix of its own and gives up, `no_peer`), but cannot open this loop's services.
    let open = OpenDirectories::new();
    let stranger_plant = |prefix: &str| {
        std::process::Command::new("setpriv")
            .args(["--reuid", "nobody", "--regid", "nogroup", "--clear-groups"])
            .arg(env!("CARGO_BIN_EXE_attitude-rt"))
            .args(["plant", "--prefix", prefix, "--rt", "off", "--duration", "0.1", "--connect-timeout", "1"])
            .env("HOME", "/nonexistent")
            .output()
            .expect("setpriv runs (the tests run as root)")
    };
    let own = stranger_plant(&format!("{prefix}-stranger"));
    assert_eq!(own.status.code(), Some(4), "with iceoryx2's directories open a stranger has a node of its own: {}", stderr(&own));
    let stranger = stranger_plant(&prefix);
    drop(open);
    // Refused at setup (exit code 1, `failed`: it cannot open the services), not after waiting
    // for a peer it could not see (4, `no_peer`) nor for a role it found taken (9).
    let message = stderr(&stranger);
    assert_eq!(stranger.status.code(), Some(1), "a stranger's plant was not refused at setup: {message}");
    assert!(message.contains("plant: cannot open or create service"), "refused for another reason: {message}");

    // The controller never saw a plant: it gives up waiting, having answered nothing.
    let out = controller.wait_with_output().unwrap();
    assert_eq!(out.status.code(), Some(4), "no plant reached the controller: {}", stderr(&out));
    assert!(!scratch.file("controller.json").exists() || read_json(&scratch.file("controller.json"))["received"] == 0);
}
