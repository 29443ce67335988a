//! `attitude-rt monitor` beside running loops of either world: its plain lines agree with the runs' final
//! reports, and its terminal UI, driven in tmux, switches loops and quits.

mod common;

use common::{command, one_pair_at_a_time, read_json, stderr, unique_prefix, Scratch};
use std::collections::HashMap;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// The `key=value` fields of one plain line.
fn fields(line: &str) -> HashMap<String, String> {
    line.split_whitespace().filter_map(|f| f.split_once('=')).map(|(k, v)| (k.to_string(), v.to_string())).collect()
}

fn number(f: &HashMap<String, String>, key: &str) -> f64 {
    f.get(key).unwrap_or_else(|| panic!("{key} missing")).parse().unwrap()
}

fn latency(report: &serde_json::Value, name: &str) -> serde_json::Value {
    report["latency"].as_array().unwrap().iter().find(|h| h["name"] == name).unwrap().clone()
}

#[test]
fn plain_lines_each_second_agree_with_the_runs_final_report() {
    plain_lines_agree_with_the_final_report("monitor-plain", &[]);
}

/// The quadrotor's loops publish the same snapshots: the monitor reads them without knowing the
/// world, and its lines agree with that run's reports as with the paper's.
#[test]
fn plain_lines_agree_with_a_quadrotor_runs_final_report() {
    plain_lines_agree_with_the_final_report("monitor-quadrotor", &["--world", "quadrotor", "--scenario", "position_step"]);
}

/// Runs a 5 s real-time loop (with `world`'s arguments) beside `monitor --plain` and checks
/// every line against the run's final reports.
fn plain_lines_agree_with_the_final_report(name: &str, world: &[&str]) {
    let _pair = one_pair_at_a_time();
    let scratch = Scratch::new(&name.replace('-', "_"));
    let prefix = unique_prefix(name);
    // The monitor runs until it is told to stop, once a line after the run says it ended: a
    // run's start (two processes, the plant's spin calibration) takes longer beside a CPU hog,
    // so no fixed number of seconds is sure to cover it.
    let mut monitor = command(&["monitor", "--prefix", &prefix, "--plain"]).stdout(Stdio::piped()).stderr(Stdio::piped()).spawn().unwrap();
    let stdout = monitor.stdout.take().unwrap();
    let (sender, received) = std::sync::mpsc::channel();
    let reader = std::thread::spawn(move || {
        for line in std::io::BufRead::lines(std::io::BufReader::new(stdout)).map_while(Result::ok) {
            let _ = sender.send(line);
        }
    });
    let (plant_json, controller_json) = (scratch.arg("plant.json"), scratch.arg("controller.json"));
    let run_args = ["run", "--mode", "realtime", "--prefix", &prefix, "--duration", "5", "--rt", "off", "--quiet"];
    let reports = ["--json", &plant_json, "--controller-json", &controller_json];
    let run = command(&[&run_args[..], world, &reports].concat()).output().unwrap();
    assert!(run.status.success(), "{}", stderr(&run));
    let mut lines: Vec<HashMap<String, String>> = Vec::new();
    while lines.last().is_none_or(|l| l.get("status").map(String::as_str) != Some("ended")) {
        let line = received.recv_timeout(Duration::from_secs(30)).unwrap_or_else(|_| panic!("no line said the run ended within 30 s: {lines:?}"));
        lines.push(fields(&line));
    }
    common::signal(&monitor, "INT");
    let monitor = monitor.wait_with_output().unwrap();
    assert!(monitor.status.success(), "{}", stderr(&monitor));
    reader.join().unwrap();
    let (plant, controller) = (read_json(&scratch.file("plant.json")), read_json(&scratch.file("controller.json")));
    // The quadrotor's report names its world; the paper's has no such key.
    assert_eq!(plant["world"].as_str(), (!world.is_empty()).then_some("quadrotor"), "the run flew the world asked for");
    // A line a second (t counts the monitor's seconds), each with the round trip's p50 and
    // p99.9 and the misses by class.
    for pair in lines.windows(2) {
        assert!(number(&pair[1], "t") > number(&pair[0], "t"), "{lines:?}");
    }
    let running: Vec<&HashMap<String, String>> = lines.iter().filter(|l| l["status"] == "running").collect();
    assert!(running.len() >= 4, "{lines:?}");
    for l in &lines {
        for key in [
            "round_trip_last_p50_us",
            "round_trip_last_p99_9_us",
            "round_trip_run_p50_us",
            "round_trip_run_p99_9_us",
            "plant_machine_stall",
            "controller_peer_late",
        ] {
            assert!(l.contains_key(key), "{key} missing from {l:?}");
        }
    }
    // Counts only grow, and the last line while it ran is within its last second of the end.
    let final_n = latency(&plant, "round_trip")["count"].as_u64().unwrap() as f64;
    for pair in running.windows(2) {
        assert!(number(pair[0], "round_trip_run_n") <= number(pair[1], "round_trip_run_n"));
    }
    let last_running = running.last().unwrap();
    assert!(final_n - number(last_running, "round_trip_run_n") <= 1.2 * number(last_running, "round_trip_last_n") + 100.0, "{last_running:?}");
    // After the run its processes' last snapshots say it ended, with the final report's numbers.
    let last = lines.last().unwrap();
    assert_eq!(last["status"], "ended", "{last:?}");
    let rtt = latency(&plant, "round_trip");
    assert_eq!(number(last, "round_trip_run_n"), final_n);
    // The line prints µs to two decimals: equal to the report's ns within that.
    for (key, field) in [("round_trip_run_p50_us", "p50_ns"), ("round_trip_run_p99_9_us", "p99_9_ns")] {
        let reported = rtt[field].as_f64().unwrap() / 1000.0;
        assert!((number(last, key) - reported).abs() <= 0.005 + 1e-9, "{key} {} against the report's {reported} µs", number(last, key));
    }
    for (who, report) in [("plant", &plant), ("controller", &controller)] {
        for class in ["own_overrun", "preempted", "machine_stall", "peer_late"] {
            assert_eq!(number(last, &format!("{who}_{class}")), report["verdict"]["classes"][class].as_f64().unwrap(), "{who} {class}");
        }
    }
    assert_eq!(number(last, "plant_cycles"), plant["transport"]["published"].as_f64().unwrap());
    let compute = latency(&controller, "compute");
    assert_eq!(number(last, "compute_run_n"), compute["count"].as_f64().unwrap());
    println!("monitor: {}", String::from_utf8_lossy(&monitor.stderr));
}

/// tmux on a private socket, removed (server killed) on drop.
struct Tmux {
    socket: String,
}

impl Tmux {
    fn run(&self, args: &[&str]) -> std::process::Output {
        Command::new("tmux").args(["-L", &self.socket]).args(args).output().expect("tmux runs")
    }

    fn screen(&self) -> String {
        String::from_utf8_lossy(&self.run(&["capture-pane", "-p", "-t", "mon"]).stdout).into_owned()
    }

    /// Waits up to 10 s for the screen to satisfy `ok`; the last screen either way.
    fn wait_for(&self, ok: impl Fn(&str) -> bool) -> (bool, String) {
        let until = Instant::now() + Duration::from_secs(10);
        loop {
            let screen = self.screen();
            if ok(&screen) || Instant::now() > until {
                return (ok(&screen), screen);
            }
            std::thread::sleep(Duration::from_millis(100));
        }
    }
}

impl Drop for Tmux {
    fn drop(&mut self) {
        let _ = self.run(&["kill-server"]);
    }
}

#[test]
fn the_terminal_ui_in_tmux_switches_loops_and_quits() {
    let _pair = one_pair_at_a_time();
    let tmux = Tmux { socket: format!("attitude-rt-test-{}", std::process::id()) };
    let (a, b) = (unique_prefix("monitor-ui-a"), unique_prefix("monitor-ui-b"));
    let program = env!("CARGO_BIN_EXE_attitude-rt");
    // Two loops at once: event waits and no spin margin, so that neither pair busy-polls.
    let quiet = ["--mode", "realtime", "--duration", "8", "--rt", "off", "--wait", "event", "--spin-margin-us", "0", "--quiet"];
    // One loop of each world: the monitor shows either without knowing which it is.
    let worlds: [&[&str]; 2] = [&[], &["--world", "quadrotor", "--scenario", "hover"]];
    let mut runs: Vec<std::process::Child> = [&a, &b]
        .iter()
        .zip(worlds)
        .map(|(p, world)| {
            command(&[&["run", "--prefix", p][..], &quiet, world].concat()).stdout(Stdio::null()).stderr(Stdio::null()).spawn().unwrap()
        })
        .collect();
    let started = tmux.run(&["new-session", "-d", "-s", "mon", "-x", "200", "-y", "60", program, "monitor"]);
    assert!(started.status.success(), "{}", String::from_utf8_lossy(&started.stderr));
    let (seen, screen) =
        tmux.wait_for(|s| s.contains(&format!("{a} (running)")) && s.contains(&format!("{b} (running)")) && s.contains("round_trip"));
    assert!(seen, "both loops listed and running:\n{screen}");
    // The detail pane names the selected loop; the arrow key selects the other.
    let detail = |s: &str| s.lines().find(|l| l.contains("restarts")).unwrap_or("").to_string();
    let first = detail(&screen);
    assert!(first.contains(&a) || first.contains(&b), "{screen}");
    assert!(screen.contains("roll angle"), "the first loop's tracking shown:\n{screen}");
    let other = if first.contains(&a) { &b } else { &a };
    assert!(tmux.run(&["send-keys", "-t", "mon", "Right"]).status.success());
    let (switched, screen) = tmux.wait_for(|s| detail(s).contains(other.as_str()));
    assert!(switched, "the other loop selected:\n{screen}");
    assert!(screen.contains("misses: own_overrun") && screen.contains("roll angle"), "{screen}");
    assert!(tmux.run(&["send-keys", "-t", "mon", "q"]).status.success());
    let until = Instant::now() + Duration::from_secs(5);
    while tmux.run(&["has-session", "-t", "mon"]).status.success() {
        assert!(Instant::now() < until, "the monitor did not quit on q:\n{}", tmux.screen());
        std::thread::sleep(Duration::from_millis(100));
    }
    for run in &mut runs {
        assert!(run.wait().unwrap().success());
    }
}
