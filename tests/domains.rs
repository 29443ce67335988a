//! iceoryx2 domains: two loops with the same service prefix in different domains never meet;
//! in one domain they close the loop as in the default one.

mod common;

use attitude_bridge::transport::remove_domain_leftovers;
use common::*;

/// The files of `domain` in /dev/shm, which are then removed: a test cleans up whatever it
/// asserts.
fn domain_files(domain: &str) -> Vec<String> {
    let prefix = format!("attrt_{domain}_");
    let files: Vec<String> = std::fs::read_dir("/dev/shm")
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|name| name.starts_with(&prefix))
        .collect();
    remove_domain_leftovers(domain);
    files
}

#[test]
fn a_domain_is_not_another_domain_with_its_name_as_a_prefix() {
    let (short, long) = (format!("p{}", std::process::id()), format!("p{}_b", std::process::id()));
    let path = |domain: &str| format!("/dev/shm/attrt_{domain}_9204dd183d1c4d8e1ff592a30766ffa6765aa8b5_node.0_10_0.global_mgmt");
    std::fs::write(path(&long), [0u8; 16]).unwrap();
    let removed = remove_domain_leftovers(&short);
    let kept = std::path::Path::new(&path(&long)).exists();
    assert_eq!(remove_domain_leftovers(&long), usize::from(kept));
    assert_eq!((removed, kept), (0, true), "removing domain {short} took domain {long}'s file");
}

#[test]
fn a_run_in_its_own_domain_equals_one_in_the_default_domain() {
    let _pair = one_pair_at_a_time();
    let scratch = Scratch::new("domain_run");
    let prefix = unique_prefix("domain_run");
    for (domain, json) in [(None, "default.json"), (Some(format!("t{}", std::process::id())), "own.json")] {
        let mut args = vec!["run", "--duration", "0.5", "--rt", "off", "--prefix", &prefix];
        if let Some(domain) = &domain {
            args.extend(["--domain", domain]);
        }
        let path = scratch.arg(json);
        args.extend(["--json", &path]);
        let out = attitude_rt(&args);
        assert!(out.status.success(), "{}", stderr(&out));
    }
    let left = domain_files(&format!("t{}", std::process::id()));
    assert!(left.is_empty(), "the last process of the domain left {left:?}");
    let (default, own) = (read_json(&scratch.file("default.json")), read_json(&scratch.file("own.json")));
    assert_eq!(default["samples"], 501);
    assert_eq!(all_axes(&default), all_axes(&own), "the same loop in another domain");
}

#[test]
fn a_plant_and_a_controller_in_different_domains_never_meet() {
    let _pair = one_pair_at_a_time();
    let prefix = unique_prefix("domain_apart");
    let pid = std::process::id();
    let (a, b) = (format!("a{pid}"), format!("b{pid}"));
    let side = |role: &str, domain: &str| {
        command(&[role, "--domain", domain, "--prefix", &prefix, "--rt", "off", "--connect-timeout", "1", "--quiet"])
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap()
    };
    let controller = side("controller", &b);
    let plant = side("plant", &a).wait_with_output().unwrap();
    let controller = controller.wait_with_output().unwrap();
    let left = [domain_files(&a), domain_files(&b)].concat();
    assert!(left.is_empty(), "the last process of each domain left {left:?}");
    // Each waited its connect timeout for a peer that was there, under the same prefix, in
    // the other domain.
    assert_eq!(plant.status.code(), Some(4), "{}", stderr(&plant));
    assert!(stderr(&plant).contains("no controller connected"), "{}", stderr(&plant));
    assert_eq!(controller.status.code(), Some(4), "{}", stderr(&controller));
}

#[test]
fn a_domain_that_is_no_file_name_is_refused_before_anything_runs() {
    let out = attitude_rt(&["run", "--duration", "0.1", "--domain", "a/b"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(stderr(&out).contains("transport.domain"), "{}", stderr(&out));
}
