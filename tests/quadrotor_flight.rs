//! The quadrotor flown closed loop from the command line (`sim --world quadrotor --scenario`):
//! what the JSON and the CSV hold, that the JSON's judgement is made of the CSV's truth, and
//! that a scenario of the other world is refused.

mod common;

use common::{attitude_rt, read_json, stderr, Scratch};

#[test]
fn a_closed_loop_quadrotor_run_writes_its_judgement_and_every_sample() {
    let scratch = Scratch::new("quadrotor_flight");
    let (json, csv) = (scratch.arg("run.json"), scratch.arg("run.csv"));
    let out = attitude_rt(&[
        "sim",
        "--world",
        "quadrotor",
        "--scenario",
        "position_step",
        "--controller",
        "bsmc",
        "--duration",
        "4",
        "--json",
        &json,
        "--csv",
        &csv,
    ]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let report = read_json(&scratch.file("run.json"));
    assert_eq!(
        (report["world"].as_str(), report["maneuver"].as_str(), report["law"].as_str()),
        (Some("quadrotor"), Some("position_step"), Some("bsmc"))
    );
    assert_eq!((report["samples"].as_u64(), report["reported"].as_u64(), report["exit_cause"].as_str()), (Some(4001), Some(4001), Some("completed")));
    let text = std::fs::read_to_string(scratch.file("run.csv")).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), 4001);
    assert!(rows.iter().all(|r| r.len() == header.len()), "every row has every column");
    let column = |name: &str| header.iter().position(|h| *h == name).unwrap_or_else(|| panic!("no column {name}"));
    let value = |row: &Vec<&str>, name: &str| row[column(name)].parse::<f64>().unwrap();
    // The reference is the step's target from the first sample on, and the JSON's largest
    // error and final position are the CSV's.
    assert_eq!([value(&rows[0], "x_ref"), value(&rows[0], "y_ref"), value(&rows[0], "z_ref")], [1.0, 1.0, 0.5]);
    let max_error = rows.iter().map(|r| value(r, "error")).fold(0.0, f64::max);
    assert_eq!(report["position"]["max"].as_f64(), Some(max_error));
    let last = rows.last().unwrap();
    let final_position: Vec<f64> = report["final_position"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect();
    assert_eq!(final_position, [value(last, "x"), value(last, "y"), value(last, "z")]);
    // ψ1 only in `attitude`.
    assert!(rows.iter().all(|r| r[column("psi_roll")].is_empty()));
}

#[test]
fn a_scenario_of_the_other_world_is_refused() {
    let out = attitude_rt(&["sim", "--scenario", "circle"]);
    assert!(out.status.code() == Some(2) && stderr(&out).contains("circle is a quadrotor scenario"), "{}", stderr(&out));
    let out = attitude_rt(&["sim", "--world", "quadrotor", "--scenario", "chirp_b"]);
    assert!(out.status.code() == Some(2) && stderr(&out).contains("the quadrotor's are hover"), "{}", stderr(&out));
    let out = attitude_rt(&["run", "--scenario", "hover"]);
    assert!(out.status.code() == Some(2) && stderr(&out).contains("hover is a quadrotor scenario"), "{}", stderr(&out));
    // Options only the paper's world reads are refused, not ignored.
    let out = attitude_rt(&["sim", "--world", "quadrotor", "--inertia-scale", "1.3", "--epsilon", "0.5"]);
    assert!(out.status.code() == Some(2) && stderr(&out).contains("--inertia-scale, --epsilon: the paper world's options"), "{}", stderr(&out));
    // A fault it would not apply is refused, not ignored: its rotors are not the paper's actuator.
    let out = attitude_rt(&["sim", "--world", "quadrotor", "--fault", "target=actuator,type=effectiveness,value=0.5,start=1,duration=0.5"]);
    assert!(out.status.code() == Some(2) && stderr(&out).contains("faults[0].target actuator is the paper world's"), "{}", stderr(&out));
    let scratch = Scratch::new("quadrotor_flight_judge");
    // So are the paper world's settings in a config file: its gains and airframe are not read.
    std::fs::write(scratch.file("paper.toml"), "[controller]\nj13 = 3.0\n[plant]\nomega_r = 100.0\n").unwrap();
    let out = attitude_rt(&["sim", "--world", "quadrotor", "--config", &scratch.arg("paper.toml")]);
    assert!(
        out.status.code() == Some(2) && stderr(&out).contains("[controller] beyond its law, [plant]: the paper world's settings"),
        "{}",
        stderr(&out)
    );
    std::fs::write(scratch.file("bad.toml"), "[flight]\nscenario = \"gust\"\n[flight.judge]\nangle_limit = -1.0\n").unwrap();
    let out = attitude_rt(&["sim", "--world", "quadrotor", "--config", &scratch.arg("bad.toml")]);
    assert!(out.status.code() == Some(2) && stderr(&out).contains("flight.judge"), "{}", stderr(&out));
}

#[test]
fn the_quadrotor_report_writes_one_row_per_law_and_scenario_and_its_figures() {
    let scratch = Scratch::new("quadrotor_report");
    let out = attitude_rt(&["report", "--world", "quadrotor", "--duration", "2", "--out", &scratch.arg("out")]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let table = std::fs::read_to_string(scratch.file("out/quadrotor-table.md")).unwrap();
    let rows: Vec<&str> = table.lines().filter(|l| l.starts_with("| ") && !l.starts_with("| scenario")).collect();
    assert_eq!(rows.len(), 15, "{table}");
    // Every row has the header's cells: no verdict's text breaks the table.
    let cells = |l: &str| l.replace("\\|", "").matches('|').count();
    assert!(rows.iter().all(|r| cells(r) == cells(table.lines().find(|l| l.starts_with("| scenario")).unwrap())), "{table}");
    let json = read_json(&scratch.file("out/quadrotor-table.json"));
    assert_eq!(json.as_array().map(Vec::len), Some(15));
    for figure in ["quadrotor_path.png", "quadrotor_altitude.png", "quadrotor_attitude.png", "quadrotor_rotors.png"] {
        let bytes = std::fs::read(scratch.file(&format!("out/{figure}"))).unwrap();
        assert!(bytes.starts_with(b"\x89PNG") && bytes.len() > 10_000, "{figure}");
    }
    let out = attitude_rt(&["report", "--world", "quadrotor", "--recording", "x.mcap", "--out", &scratch.arg("out")]);
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
}

#[test]
fn report_faults_world_quadrotor_writes_the_6_dof_robustness_table() {
    let scratch = Scratch::new("quadrotor_fault_report");
    let out = attitude_rt(&["report", "--world", "quadrotor", "--faults", "--duration", "6", "--out", &scratch.arg("out")]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let table = std::fs::read_to_string(scratch.file("out/fault-robustness-quadrotor.md")).unwrap();
    let header = table.lines().find(|l| l.starts_with("| fault")).unwrap();
    let rows: Vec<&str> = table.lines().filter(|l| l.starts_with("| ") && !l.starts_with("| fault")).collect();
    // Nine rows of the matrix for each of the three laws, each with the header's cells (a
    // crash's cause, with its |roll|, does not break the table).
    let cells = |l: &str| l.replace("\\|", "").matches('|').count();
    assert_eq!(rows.len(), 27, "{table}");
    assert!(rows.iter().all(|r| cells(r) == cells(header)), "{table}");
    let json = read_json(&scratch.file("out/fault-robustness-quadrotor.json"));
    let cases = json.as_array().unwrap();
    let of = |fault: &'static str| cases.iter().filter(move |c| c["fault"] == fault);
    // The clean hover passes with every law; one rotor off turns the airframe over, named.
    assert!(of("none").all(|c| c["run"]["tracking_pass"] == true && c["run"]["attitude_source"] == "imu"));
    assert!(of("rotor_off").all(|c| c["run"]["crashed"]["cause"].as_str().is_some_and(|s| s.starts_with("turned over"))));
    assert!(of("rotor_off").all(|c| c["judgement"]["crashed_in_window"] == true));
}
