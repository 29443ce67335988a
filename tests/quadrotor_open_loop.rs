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

/// The `[quadrotor]` tables flown: both layouts, both motor modes, IMU on and off, and one that
/// changes every other key (spin set, initial state, switches, limits, sub-steps, IMU model).
const TABLES: [&str; 5] = [
    "layout = \"plus\"\ntau_m = 0.02\nimu = true\n",
    "layout = \"x\"\ntau_m = 0.02\nimu = false\n",
    "layout = \"plus\"\ntau_m = 0\nimu = false\n",
    "layout = \"x\"\ntau_m = 0\nimu = true\n",
    "layout = \"x\"\nspin = [-1, 1, -1, 1]\nattitude = [0.2, -0.15, 0.6]\nrates = [0.3, -0.2, 0.1]\nposition = [1, 2, 3]\n\
     velocity = [0.5, -0.25, 0.1]\nrotor_speeds = [500, 600, 700, 650]\ngyro = false\nspinup = false\ndrag = false\n\
     omega_min = 100\nomega_max = 900\nsubsteps = 4\ntau_m = 0.05\nm = 0.5\nixx = 5e-3\nimu = true\nimu_seed = 7\n\
     n_g = 1e-3\nk_a = 1e-2\nb_g0 = [0.01, 0, -0.02]\n",
];

#[test]
fn the_open_loop_quadrotor_equals_the_reference_in_every_column() {
    let scratch = Scratch::new("quadrotor_open_loop");
    for (case, table) in TABLES.iter().enumerate() {
        // The last table also runs at another rate.
        let rate: f64 = if case == TABLES.len() - 1 { 500.0 } else { 1000.0 };
        let intervals = rate as u64;
        std::fs::write(scratch.file("cmds.csv"), commands(intervals, 1.0 / rate)).unwrap();
        std::fs::write(scratch.file("quad.toml"), format!("[quadrotor]\n{table}")).unwrap();
        let (ours, theirs) = (scratch.file("ours.csv"), scratch.file("reference.csv"));
        let rate_arg = rate.to_string();
        let out = attitude_rt(&[
            "sim",
            "--world",
            "quadrotor",
            "--motors",
            &scratch.arg("cmds.csv"),
            "--rate",
            &rate_arg,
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
            .args([script, &scratch.arg("cmds.csv"), &rate_arg, "1", &scratch.arg("quad.toml"), &scratch.arg("reference.csv")])
            .output()
            .expect("python3 runs the reference (the suite needs python3 3.11 or later, for tomllib)");
        assert!(reference.status.success(), "{}", String::from_utf8_lossy(&reference.stderr));
        let (header, rows) = parsed(&ours, true);
        let imu = table.contains("imu = true");
        let expected = "k,t,x,y,z,vx,vy,vz,qw,qx,qy,qz,roll,pitch,yaw,p,q,r,w1,w2,w3,w4,c1,c2,c3,c4";
        assert_eq!(header, if imu { format!("{expected},gx,gy,gz,ax,ay,az") } else { expected.to_string() });
        // The reference writes no header: its first row is sample 0.
        let reference_rows = parsed(&theirs, false).1;
        assert_eq!((rows.len(), reference_rows.len()), (intervals as usize + 1, intervals as usize + 1), "table {case}");
        for (row, other) in rows.iter().zip(&reference_rows) {
            assert_eq!(row.len(), other.len());
            for (j, (a, b)) in row.iter().zip(other).enumerate() {
                assert!(a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan()), "table {case}: row {} column {j}: {a} vs {b}", row[0]);
            }
        }
        // The clip reached the log: 1200 → ω_max at k = 300, −10 → ω_min at k = 400.
        let omega_max = if case == TABLES.len() - 1 { 900.0 } else { 1000.0 };
        let omega_min = if case == TABLES.len() - 1 { 100.0 } else { 0.0 };
        assert_eq!((rows[300][24], rows[400][25]), (omega_max, omega_min), "table {case}");
        assert!(rows[intervals as usize][22..26].iter().all(|c| c.is_nan()), "no command at the last sample");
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
