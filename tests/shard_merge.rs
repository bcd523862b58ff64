//! `tprf render --shard K/N` and `tprf merge`: four shard processes of the Cornell box merged
//! are the same bits as one run (every pixel row of the total, each layer and their standard
//! errors, and the counts of what was left out); a shard taken from Slurm's array variables is
//! the one `--shard` names; an incomplete or mixed set of parts is refused by name.

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Command;

fn tprf(args: &[&str], env: &[(&str, &str)]) -> std::process::Output {
    let mut c = Command::new(env!("CARGO_BIN_EXE_tprf"));
    c.args(args);
    for (k, v) in env {
        c.env(k, v);
    }
    // The shards of the test must not pick up a Slurm job the test itself runs in.
    for k in [
        "SLURM_ARRAY_TASK_ID",
        "SLURM_ARRAY_TASK_COUNT",
        "SLURM_ARRAY_TASK_MIN",
    ] {
        if !env.iter().any(|(name, _)| *name == k) {
            c.env_remove(k);
        }
    }
    c.output().unwrap()
}

fn ok(out: std::process::Output) -> std::process::Output {
    assert!(
        out.status.success(),
        "{}\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

fn read(path: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

fn scene() -> String {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("scenes/cornell-box.json")
        .display()
        .to_string()
}

/// The whole Cornell box at the test's settings into `out`, with `env` set.
fn render(out: &Path, env: &[(&str, &str)]) {
    let (out, s) = (out.display().to_string(), scene());
    ok(tprf(
        &["render", &s, "--samples", "64", "--seed", "7", "-o", &out],
        env,
    ));
}

/// The parts of a result the merge must reproduce bit for bit.
fn data(doc: &Value) -> Vec<(&'static str, Value)> {
    let mut v: Vec<(&'static str, Value)> =
        ["total", "total_std_error", "layers", "layer_std_error"]
            .into_iter()
            .map(|k| (k, doc[k].clone()))
            .collect();
    for (k, field) in [
        ("paths_cut_past_window", "left_out"),
        ("paths_at_depth_cap", "left_out"),
        ("energy_bound", "left_out"),
        ("paths", "stats"),
        ("rays", "stats"),
        ("shadow_rays", "stats"),
    ] {
        v.push((k, doc[field][k].clone()));
    }
    v
}

#[test]
fn four_shards_merged_are_the_same_bits_as_one_run() {
    let dir = tempfile::tempdir().unwrap();
    let one = dir.path().join("one.json");
    render(&one, &[]);
    let parts: Vec<PathBuf> = (0..4)
        .map(|k| dir.path().join(format!("part-{k}.json")))
        .collect();
    // Four processes at once, as an array job would run them.
    let children: Vec<_> = parts
        .iter()
        .enumerate()
        .map(|(k, p)| {
            let shard = format!("{k}/4");
            let out = p.display().to_string();
            Command::new(env!("CARGO_BIN_EXE_tprf"))
                .args([
                    "render",
                    &scene(),
                    "--samples",
                    "64",
                    "--seed",
                    "7",
                    "-o",
                    &out,
                    "--shard",
                    &shard,
                ])
                .env_remove("SLURM_ARRAY_TASK_ID")
                .env_remove("SLURM_ARRAY_TASK_COUNT")
                .spawn()
                .unwrap()
        })
        .collect();
    for mut c in children {
        assert!(c.wait().unwrap().success());
    }
    let merged = dir.path().join("merged.json");
    // In another order than their indices: the merge sorts them.
    let order = [2, 0, 3, 1];
    let mut args: Vec<String> = vec!["merge".into()];
    args.extend(order.iter().map(|&k| parts[k].display().to_string()));
    args.extend(["-o".into(), merged.display().to_string()]);
    let refs: Vec<&str> = args.iter().map(String::as_str).collect();
    ok(tprf(&refs, &[]));
    let (a, b) = (read(&one), read(&merged));
    for ((name, x), (_, y)) in data(&a).iter().zip(data(&b)) {
        assert!(*x == y, "{name} differs between one run and the merge");
    }
    // Each shard alone holds only its own pixels.
    let part = read(&parts[1]);
    assert_eq!(part["shard"]["pixels"], serde_json::json!([256, 512]));
    let row = |doc: &Value, p: usize| doc["total"][p].clone();
    assert!(row(&part, 0).as_array().unwrap().iter().all(|v| v == 0.0));
    assert_eq!(row(&part, 300), row(&a, 300));

    // Slurm's array variables name the same shard as --shard 2/4.
    let from_slurm = dir.path().join("slurm-2.json");
    render(
        &from_slurm,
        &[
            ("SLURM_ARRAY_TASK_ID", "3"),
            ("SLURM_ARRAY_TASK_MIN", "1"),
            ("SLURM_ARRAY_TASK_COUNT", "4"),
        ],
    );
    let (s, p) = (read(&from_slurm), read(&parts[2]));
    assert_eq!(s["shard"], p["shard"]);
    assert!(data(&s) == data(&p));

    // Three of four parts, or a part of another seed, are refused.
    let merged2 = dir.path().join("m2.json").display().to_string();
    let three: Vec<String> = parts[..3].iter().map(|p| p.display().to_string()).collect();
    let mut args: Vec<&str> = vec!["merge"];
    args.extend(three.iter().map(String::as_str));
    args.extend(["-o", &merged2]);
    let out = tprf(&args, &[]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success() && err.contains("missing: 3"), "{err}");
    let other = dir.path().join("other-seed.json");
    let o = other.display().to_string();
    let s = scene();
    ok(tprf(
        &[
            "render",
            &s,
            "--samples",
            "64",
            "--seed",
            "8",
            "-o",
            &o,
            "--shard",
            "3/4",
        ],
        &[],
    ));
    let mut args: Vec<&str> = vec!["merge"];
    args.extend(three.iter().map(String::as_str));
    args.extend([o.as_str(), "-o", &merged2]);
    let out = tprf(&args, &[]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success() && err.contains("`seed` differs"),
        "{err}"
    );
    // A shard needs JSON output and the path tracer.
    let csv = dir.path().join("x.csv").display().to_string();
    let out = tprf(
        &["render", &s, "--samples", "8", "-o", &csv, "--shard", "0/2"],
        &[],
    );
    assert!(!out.status.success() && String::from_utf8_lossy(&out.stderr).contains("-o PART.json"));
}
