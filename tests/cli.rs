//! The `attitude-rt sim` command: its JSON, its CSV and its answers to bad input.

mod common;

use common::{attitude_rt, stderr, Scratch};

#[test]
fn sim_writes_json_in_the_documented_shape_and_a_matching_csv() {
    let scratch = Scratch::new("sim_writes_json_in_the_documented_shape_and_a_matching_csv");
    let json = scratch.file("shape.json");
    let csv = scratch.file("shape.csv");
    let out = attitude_rt(&[
        "sim",
        "--controller",
        "bsmc",
        "--scenario",
        "chirp_a",
        "--duration",
        "1",
        "--rate",
        "2000",
        "--json",
        json.to_str().unwrap(),
        "--csv",
        csv.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    let stdout = String::from_utf8(out.stdout).unwrap();
    assert!(stdout.contains("roll") && stdout.contains("RMSE"), "{stdout}");

    let report: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    assert_eq!(report["controller"], "bsmc");
    assert_eq!(report["scenario"], "chirp_a");
    assert_eq!(report["rate_hz"], 2000.0);
    assert_eq!(report["samples"], 2001);
    assert_eq!(report["diverged"], false);
    for axis in ["roll", "pitch", "yaw"] {
        let a = &report["axes"][axis];
        for key in [
            "rmse_lambda1",
            "rmse_lambda1_after_4_5s",
            "max_abs_lambda1",
            "max_abs_angle",
            "settling_time",
            "effort",
            "tv",
            "tv2",
            "do_rmse",
            "projection_hits",
        ] {
            assert!(a[key].is_number() || (key == "rmse_lambda1_after_4_5s" && a[key].is_null()), "{axis}.{key}: {}", a[key]);
        }
        assert!(a["barrier_violated"].is_boolean() && a["angle_within_limit"].is_boolean());
        let gains = &a["gains_final"];
        assert_eq!(gains["H"].as_array().unwrap().len(), 2);
        assert_eq!(gains["xi_hat"].as_array().unwrap().len(), 2);
        assert!(gains["h1"].is_number() && gains["h2"].is_number());
    }

    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(header[0], "t");
    assert_eq!(header.len(), 1 + 3 * 15);
    assert!(header.contains(&"roll_lambda1") && header.contains(&"yaw_d_hat"));
    let rows: Vec<Vec<f64>> = lines.map(|l| l.split(',').map(|v| v.parse().unwrap()).collect()).collect();
    assert_eq!(rows.len(), 2001);
    assert_eq!(rows[2000][0], 1.0);
    // The CSV carries the exact samples: the JSON's max |λ1| is the CSV column's maximum.
    let col = header.iter().position(|h| *h == "roll_lambda1").unwrap();
    let max = rows.iter().map(|r| r[col].abs()).fold(0.0, f64::max);
    assert_eq!(max, report["axes"]["roll"]["max_abs_lambda1"].as_f64().unwrap());
}

#[test]
fn unknown_names_are_refused_with_the_allowed_values_and_exit_code_2() {
    let out = attitude_rt(&["sim", "--scenario", "chirp_c"]);
    assert_eq!(out.status.code(), Some(2));
    let message = stderr(&out);
    assert!(message.contains("chirp_c") && message.contains("chirp_b"), "{message}");

    let out = attitude_rt(&["sim", "--controller", "pid"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(stderr(&out).contains("pbntsmc"), "{}", stderr(&out));
}

#[test]
fn out_of_range_options_name_the_field_and_exit_2() {
    for (args, field) in [
        (vec!["sim", "--epsilon", "0"], "controller.epsilon"),
        (vec!["sim", "--rate", "-5"], "rate_hz"),
        (vec!["sim", "--inertia-scale", "0"], "plant.inertia_scale"),
        (vec!["sim", "--omega-r", "nan"], "omega_r"),
    ] {
        let out = attitude_rt(&args);
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        let message = stderr(&out);
        assert!(message.contains(field), "{args:?}: {message}");
        assert!(!message.contains("panicked"), "{message}");
    }
}

#[test]
fn malformed_config_files_name_the_key_and_exit_2() {
    let scratch = Scratch::new("malformed_config_files_name_the_key_and_exit_2");
    for (text, expected) in [
        ("[controller]\nthetta = 0.001\n", "thetta"),
        ("[controller]\ntheta = -0.001\n", "controller.theta"),
        ("[controller]\nj9 = [0.05, 0.035]\n", "j9"),
        ("rate_hz = \"fast\"\n", "rate_hz"),
        ("[plant]\nsubsteps = 0\n", "plant.substeps"),
        ("scenario = \"windy\"\n", "windy"),
        ("[[faults]]\ntarget = \"rate\"\ntype = \"delay\"\nvalue = 0.5\nstart = 0.0\nduration = 1.0\n", "faults[0].value of a delay"),
        ("[[faults]]\ntarget = \"actuator\"\ntype = \"bias\"\nstart = 0.0\n", "duration"),
    ] {
        let path = scratch.file("bad.toml");
        std::fs::write(&path, text).unwrap();
        let out = attitude_rt(&["sim", "--config", path.to_str().unwrap()]);
        assert_eq!(out.status.code(), Some(2), "{text}");
        let message = stderr(&out);
        assert!(message.contains(expected), "{text}: {message}");
    }
    let out = attitude_rt(&["sim", "--config", "/nonexistent/attitude.toml"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(stderr(&out).contains("/nonexistent/attitude.toml"));
    // The same refusals for --fault, on every command that runs the plant.
    for command in ["sim", "plant", "run"] {
        let rt: &[&str] = if command == "sim" { &[] } else { &["--rt", "off"] };
        let out = attitude_rt(&[&[command, "--fault", "target=rate,type=bais,start=0,duration=1"][..], rt].concat());
        assert_eq!(out.status.code(), Some(2), "{command}: {}", stderr(&out));
        assert!(stderr(&out).contains("unknown variant `bais`"), "{command}: {}", stderr(&out));
    }
}

#[test]
fn config_file_values_apply_and_options_override_them() {
    let scratch = Scratch::new("config_file_values_apply_and_options_override_them");
    let path = scratch.file("good.toml");
    std::fs::write(&path, "scenario = \"nominal\"\nduration = 0.5\n[controller]\nlaw = \"bntsmc\"\n").unwrap();
    let json = scratch.file("good.json");
    let out = attitude_rt(&["sim", "--config", path.to_str().unwrap(), "--controller", "pbntsmc", "--json", json.to_str().unwrap()]);
    assert!(out.status.success(), "{}", stderr(&out));
    let report: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    assert_eq!(report["scenario"], "nominal");
    assert_eq!(report["controller"], "pbntsmc");
    assert_eq!(report["samples"], 501);
}

#[test]
fn paper_adaptation_reports_divergence_without_a_panic() {
    let scratch = Scratch::new("paper_adaptation_reports_divergence_without_a_panic");
    let json = scratch.file("paper.json");
    let out = attitude_rt(&["sim", "--adapt", "paper", "--projection", "off", "--json", json.to_str().unwrap()]);
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(String::from_utf8(out.stdout).unwrap().contains("DIVERGED"));
    let report: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    assert_eq!(report["diverged"], true);
}
