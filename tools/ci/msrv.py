#!/usr/bin/env python3
"""The declared MSRV holds: every crate of ours declares the workspace's rust-version, and it is at
least the rust-version of every dependency (cargo metadata; it fetches what the lock file names for other platforms from the registry where missing). Uses of std APIs newer than
the declared version are clippy's `incompatible_msrv` lint (on in `.ci/run`'s clippy step)."""
import json
import subprocess
import sys


def version(s):
    v = [int(x) for x in s.split(".")]
    return tuple(v + [0] * (3 - len(v)))


def main():
    meta = json.loads(
        subprocess.run(
            ["cargo", "metadata", "--format-version", "1", "--locked"], check=True, capture_output=True, text=True
        ).stdout
    )
    ours = set(meta["workspace_members"])
    declared = {p["name"]: p.get("rust_version") for p in meta["packages"] if p["id"] in ours}
    wrong = {n: v for n, v in declared.items() if v is None}
    if wrong:
        sys.exit(f"crates without rust-version: {sorted(wrong)}: add rust-version.workspace = true")
    msrv = max(version(v) for v in declared.values())
    if len(set(declared.values())) != 1:
        sys.exit(f"crates declare different rust-versions: {declared}")
    newer = [
        (p["name"], p["version"], p["rust_version"])
        for p in meta["packages"]
        if p["id"] not in ours and p.get("rust_version") and version(p["rust_version"]) > msrv
    ]
    if newer:
        sys.exit(f"dependencies need a newer Rust than the declared {declared}: {newer}: raise rust-version")
    shown = ".".join(map(str, msrv))
    print(f"MSRV {shown}: declared by {len(declared)} crates, at least every dependency's")


if __name__ == "__main__":
    main()
