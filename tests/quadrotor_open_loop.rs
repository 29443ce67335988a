//! The quadrotor flown open loop (`sim --world quadrotor --motors`) against a second
//! implementation of `../shared/docs/quadrotor-model.md` in plain Python
//! (`tests/reference/quadrotor_open_loop.py`): every column, the state's bit for bit, in both
//! layouts, with instantaneous and lagging motors, with the IMU on and off.

mod common;

use common::{attitude_rt, stderr, Scratch};
use std::fmt::Write as _;
use std::process::Command;

/// A profile that exercises every rotor, the spin-up torque (a step at 0.5 s) and the clip
/// (a command above ω_max and one below ω_min).
fn commands(intervals: u64, dt: f64) -> String {
    let mut s = String::from("t,w1,w2,w3,w4\n");
    for k in 0..intervals {
        let t = k as f64 * dt;
        let w1 = 620.6107621696593 + 40.0 * (3.0 * t).sin();
        let w2 = if t < 0.5 { 600.0 } else { 660.0 };
        let w3 = if k == 300 { 1200.0 } else { 615.0 };
        let w4 = if k == 400 { -10.0 } else { 630.0 + 15.0 * (7.0 * t).cos() };
        let _ = writeln!(s, "{t},{w1},{w2},{w3},{w4}");
    }
    s
}

/// The header (with `headed`) and the rows of a CSV file, as parsed doubles.
fn parsed(path: &std::path::Path, headed: bool) -> (String, Vec<Vec<f64>>) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header = if headed { lines.next().unwrap_or_default().to_string() } else { String::new() };
    (header, lines.map(|l| l.split(',').map(|v| v.parse().unwrap()).collect()).collect())
}

#[test]
fn the_open_loop_quadrotor_equals_the_reference_in_every_column() {
    let scratch = Scratch::new("quadrotor_open_loop");
    let (rate, duration) = (1000.0, 1.0);
    std::fs::write(scratch.file("cmds.csv"), commands(1000, 1.0 / rate)).unwrap();
    for (layout, tau_m, imu) in [("plus", "0.02", true), ("x", "0.02", false), ("plus", "0", false), ("x", "0", true)] {
        let config = scratch.file("quad.toml");
        std::fs::write(&config, format!("[quadrotor]\nlayout = \"{layout}\"\ntau_m = {tau_m}\nimu = {imu}\n")).unwrap();
        let (ours, theirs) = (scratch.file("ours.csv"), scratch.file("reference.csv"));
        let out = attitude_rt(&[
            "sim",
            "--world",
            "quadrotor",
            "--motors",
            &scratch.arg("cmds.csv"),
            "--rate",
            "1000",
            "--duration",
            "1",
            "--config",
            &scratch.arg("quad.toml"),
            "--csv",
            &scratch.arg("ours.csv"),
            "--quiet",
        ]);
        assert!(out.status.success(), "{}", stderr(&out));
        let script = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/reference/quadrotor_open_loop.py");
        let reference = Command::new("python3")
            .args([script, &scratch.arg("cmds.csv"), &rate.to_string(), &duration.to_string(), layout, tau_m, if imu { "1" } else { "0" }])
            .arg(&theirs)
            .output()
            .expect("python3 runs the reference (the suite needs python3)");
        assert!(reference.status.success(), "{}", String::from_utf8_lossy(&reference.stderr));
        let (header, rows) = parsed(&ours, true);
        let expected = "k,t,x,y,z,vx,vy,vz,qw,qx,qy,qz,roll,pitch,yaw,p,q,r,w1,w2,w3,w4,c1,c2,c3,c4";
        assert_eq!(header, if imu { format!("{expected},gx,gy,gz,ax,ay,az") } else { expected.to_string() });
        // The reference writes no header: its first row is sample 0.
        let reference_rows = parsed(&theirs, false).1;
        assert_eq!(reference_rows.len(), rows.len(), "{layout} τ_m {tau_m}");
        assert_eq!(rows.len(), 1001);
        for (row, other) in rows.iter().zip(&reference_rows) {
            assert_eq!(row.len(), other.len());
            for (j, (a, b)) in row.iter().zip(other).enumerate() {
                assert!(a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan()), "{layout} τ_m {tau_m}: row {} column {j}: {a} vs {b}", row[0]);
            }
        }
        // The clip reached the log: 1200 → ω_max at k = 300, −10 → ω_min at k = 400.
        assert_eq!((rows[300][24], rows[400][25]), (1000.0, 0.0));
        assert!(rows[1000][22..26].iter().all(|c| c.is_nan()), "no command at the last sample");
    }
}

#[test]
fn a_command_file_that_does_not_fit_the_run_is_refused_with_its_line() {
    let scratch = Scratch::new("quadrotor_bad_commands");
    let run = |text: &str| {
        std::fs::write(scratch.file("cmds.csv"), text).unwrap();
        let out = attitude_rt(&["sim", "--world", "quadrotor", "--motors", &scratch.arg("cmds.csv"), "--rate", "100", "--duration", "0.02"]);
        (out.status.code(), stderr(&out))
    };
    let (code, err) = run("t,w1,w2,w3,w4\n0,600,600,600,600\n");
    assert_eq!(code, Some(2));
    assert!(err.contains("1 rows for 2 intervals"), "{err}");
    let (code, err) = run("t,w1,w2,w3\n0,600,600,600\n0.01,600,600,600\n");
    assert!(code == Some(2) && err.contains("header t,w1,w2,w3,w4"), "{err}");
    let (code, err) = run("t,w1,w2,w3,w4\n0,600,600,600,600\n0.02,600,600,600,600\n");
    assert!(code == Some(2) && err.contains("line 3") && err.contains("not interval 1's start"), "{err}");
    let (code, err) = run("t,w1,w2,w3,w4\n0,600,NaN,600,600\n0.01,600,600,600,600\n");
    assert!(code == Some(2) && err.contains("line 2: every value must be finite"), "{err}");
    let (code, err) = run("t,w1,w2,w3,w4\n0,600,600,600,600\n0.01,600,600,600,600\n");
    assert_eq!(code, Some(0), "{err}");
    let out = attitude_rt(&["sim", "--motors", &scratch.arg("cmds.csv")]);
    assert!(out.status.code() == Some(2) && stderr(&out).contains("add --world quadrotor"));
}
