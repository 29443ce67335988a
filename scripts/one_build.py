#!/usr/bin/env python3
"""Does the README's second command compile a dependency the first one already compiled?

Compares the units Cargo would build for `cargo build --release` (what `cargo run --release --
run` builds) and for `cargo test --release --workspace --no-run`, from their unit graphs
(`--unit-graph`, a nightly Cargo option; nothing is compiled). A dependency unit of the second
build that shares its crate with the first build but is not one of the first build's units
(other features, or the same crate for the other side of host and target) is compiled again:
each is printed with the first build's units of that crate, and the script exits 1. Add what it
prints to `workspace-hack/Cargo.toml` (`[dependencies]` for opt-level 3, the target;
`[build-dependencies]` for opt-level 0, build scripts and proc macros) with exactly those
features, and run it again.

Usage: python3 scripts/one_build.py   (needs `rustup toolchain install nightly`)
"""

import json
import subprocess
import sys

FIRST = ["build", "--release"]
SECOND = ["test", "--release", "--workspace", "--no-run"]


def units(args):
    """The dependency units of one cargo command, as comparable keys."""
    out = subprocess.run(
        ["cargo", "+nightly", *args, "--unit-graph", "-Z", "unstable-options"],
        check=True,
        capture_output=True,
        text=True,
    ).stdout
    keys = set()
    for u in json.loads(out)["units"]:
        if u["pkg_id"].startswith("path+"):
            continue  # a workspace member: built for its tests, not a dependency
        keys.add(
            (
                u["pkg_id"].split("#")[1],
                u["target"]["name"],
                u["mode"],
                json.dumps(u["profile"], sort_keys=True),
                u["platform"],
                tuple(u["features"]),
            )
        )
    return keys


def describe(unit):
    profile = json.loads(unit[3])
    side = "target" if profile["opt_level"] != "0" else "host"
    return f"{unit[0]} {unit[1]} ({unit[2]}, {side}) features {list(unit[5])}"


def main():
    first, second = units(FIRST), units(SECOND)
    crates = {u[0] for u in first}
    again = sorted(u for u in second - first if u[0] in crates)
    for u in again:
        print("compiled again:", describe(u))
        for f in sorted(f for f in first if f[0] == u[0] and f[1] == u[1] and f[2] == u[2]):
            print("    first build:", describe(f))
    print(f"{len(first)} units in the first build, {len(second)} in the second, {len(again)} compiled again")
    return 1 if again else 0


if __name__ == "__main__":
    sys.exit(main())
