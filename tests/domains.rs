//! iceoryx2 domains: two loops with the same service prefix in different domains never meet;
//! in one domain they close the loop as in the default one.

mod common;

use attitude_bridge::transport::remove_domain_leftovers;
use common::*;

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
    remove_domain_leftovers(&format!("t{}", std::process::id()));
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
    remove_domain_leftovers(&a);
    remove_domain_leftovers(&b);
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
