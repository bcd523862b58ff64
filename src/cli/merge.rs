//! `tprf merge PARTS... -o OUT.json`: the shards of one path render (`tprf render --shard K/N
//! -o part-K.json`) put back together. Each pixel's rows are copied from the shard that rendered
//! it, so the merge is the same bits as one run with the same settings; counts add up. The parts
//! must be one render's: same scene (by hash), method, seed, samples, bounces, quantity, time
//! axis and pixels, one shard of each index 0..N-1.

use anyhow::{Context, Result, anyhow, bail};
use clap::Args;
use serde_json::Value;
use std::path::PathBuf;

#[derive(Args)]
pub struct MergeArgs {
    /// The shards' JSON files, in any order.
    #[arg(required = true)]
    parts: Vec<PathBuf>,
    /// The merged TPRF (JSON).
    #[arg(short, long)]
    output: PathBuf,
}

const PART_FILE: tprf::json_file::JsonKind = tprf::json_file::JsonKind {
    what: "shard of a render",
    max_bytes: 1 << 36,
};

/// Fields every shard of one render shares.
const SHARED: [&str; 10] = [
    "tool_version",
    "scene",
    "method",
    "seed",
    "samples_per_pixel",
    "sampling",
    "max_bounce",
    "quantity",
    "time_axis",
    "pixels",
];

/// Arrays of one row per pixel (directly, or one such array per layer).
const PER_PIXEL: [&str; 2] = ["total", "total_std_error"];
const PER_LAYER_PER_PIXEL: [&str; 2] = ["layers", "layer_std_error"];

pub fn run(args: MergeArgs) -> Result<()> {
    super::preflight::writable(&args.output, "-o")?;
    let mut parts: Vec<(PathBuf, Value, (usize, usize))> = Vec::new();
    let mut count = None;
    for path in &args.parts {
        let text = tprf::json_file::read_text(path, &PART_FILE)?;
        let doc: Value = serde_json::from_str(&text)
            .with_context(|| format!("{}: not a JSON document", path.display()))?;
        let shard = doc.get("shard").ok_or_else(|| {
            anyhow!(
                "{}: not a shard (no `shard` field): render it with --shard K/N",
                path.display()
            )
        })?;
        let field = |name: &str| -> Result<usize> {
            shard
                .get(name)
                .and_then(Value::as_u64)
                .map(|v| v as usize)
                .ok_or_else(|| anyhow!("{}: shard.{name} is not a whole number", path.display()))
        };
        let (index, n) = (field("index")?, field("count")?);
        let range = shard
            .get("pixels")
            .and_then(Value::as_array)
            .and_then(|r| Some((r.first()?.as_u64()? as usize, r.get(1)?.as_u64()? as usize)))
            .ok_or_else(|| anyhow!("{}: shard.pixels is not [first, end]", path.display()))?;
        match count {
            None => count = Some(n),
            Some(c) if c != n => bail!(
                "{}: shard {index} of {n}, but {} is of {c}: parts of different splits",
                path.display(),
                args.parts[0].display()
            ),
            _ => {}
        }
        if let Some((other, ..)) = parts.iter().find(|(_, d, _)| d["shard"]["index"] == index) {
            bail!(
                "{} and {} are both shard {index}",
                other.display(),
                path.display()
            );
        }
        if let Some((first, first_doc, _)) = parts.first() {
            for key in SHARED {
                if doc.get(key) != first_doc.get(key) {
                    bail!(
                        "{}: `{key}` differs from {}'s: the parts are not of one render",
                        path.display(),
                        first.display()
                    );
                }
            }
        }
        parts.push((path.clone(), doc, range));
    }
    let count = count.unwrap_or(0);
    if parts.len() != count {
        let have: Vec<u64> = parts
            .iter()
            .filter_map(|(_, d, _)| d["shard"]["index"].as_u64())
            .collect();
        let missing: Vec<String> = (0..count as u64)
            .filter(|k| !have.contains(k))
            .map(|k| k.to_string())
            .collect();
        bail!(
            "the render was split into {count} shards; missing: {}",
            missing.join(", ")
        );
    }
    parts.sort_by_key(|(_, d, _)| d["shard"]["index"].as_u64());
    let merged = merge(&parts)?;
    let bytes = serde_json::to_vec(&merged)?;
    tprf::files::write_atomically(&args.output, &bytes)?;
    println!("merged     {count} shards into {}", args.output.display());
    Ok(())
}

/// One document from the parts (sorted by shard index): rows from their owners, counts summed.
fn merge(parts: &[(PathBuf, Value, (usize, usize))]) -> Result<Value> {
    let mut out = parts[0].1.clone();
    let object = out
        .as_object_mut()
        .ok_or_else(|| anyhow!("{}: not a JSON object", parts[0].0.display()))?;
    object.remove("shard");
    let rows = |doc: &Value, path: &[&str]| -> Option<Vec<Value>> {
        let mut v = doc;
        for key in path {
            v = v.get(key)?;
        }
        v.as_array().cloned()
    };
    let take_rows = |out: &mut Value, path: &[&str]| -> Result<()> {
        let mut target = &mut *out;
        for key in path {
            target = target
                .get_mut(*key)
                .ok_or_else(|| anyhow!("no `{}` in the first part", path.join(".")))?;
        }
        let target = target
            .as_array_mut()
            .ok_or_else(|| anyhow!("`{}` is not an array", path.join(".")))?;
        for (file, doc, (first, end)) in parts {
            let source = rows(doc, path)
                .ok_or_else(|| anyhow!("{}: no `{}` array", file.display(), path.join(".")))?;
            if source.len() != target.len() || *end > target.len() || first > end {
                bail!(
                    "{}: `{}` has {} pixel rows, the first part {}; its pixels are {first}..{end}",
                    file.display(),
                    path.join("."),
                    source.len(),
                    target.len()
                );
            }
            target[*first..*end].clone_from_slice(&source[*first..*end]);
        }
        Ok(())
    };
    for key in PER_PIXEL {
        take_rows(&mut out, &[key])?;
    }
    for key in PER_LAYER_PER_PIXEL {
        let names: Vec<String> = out
            .get(key)
            .and_then(Value::as_object)
            .map(|m| m.keys().cloned().collect())
            .unwrap_or_default();
        for name in names {
            take_rows(&mut out, &[key, &name])?;
        }
    }
    // What the parts counted adds up.
    let sum_u64 = |path: [&str; 2]| -> Value {
        parts
            .iter()
            .map(|(_, d, _)| d[path[0]][path[1]].as_u64().unwrap_or(0))
            .sum::<u64>()
            .into()
    };
    for path in [
        ["left_out", "paths_cut_past_window"],
        ["left_out", "paths_at_depth_cap"],
        ["stats", "paths"],
        ["stats", "rays"],
        ["stats", "shadow_rays"],
    ] {
        out[path[0]][path[1]] = sum_u64(path);
    }
    let throughput: f64 = parts
        .iter()
        .map(|(_, d, _)| {
            d["left_out"]["depth_cap_throughput"]
                .as_f64()
                .unwrap_or(0.0)
        })
        .sum();
    out["left_out"]["depth_cap_throughput"] = throughput.into();
    let all_zero_bound = parts
        .iter()
        .all(|(_, d, _)| d["left_out"]["energy_bound"].as_f64() == Some(0.0));
    out["left_out"]["energy_bound"] = if all_zero_bound {
        0.0.into()
    } else {
        Value::Null
    };
    let notes: Vec<&str> = parts
        .iter()
        .filter_map(|(_, d, _)| d["left_out"]["note"].as_str())
        .collect();
    if notes.iter().any(|n| *n != notes[0]) {
        let mut distinct: Vec<&str> = Vec::new();
        for n in notes {
            if !distinct.contains(&n) {
                distinct.push(n);
            }
        }
        out["left_out"]["note"] = format!("the shards say: {}", distinct.join(" / ")).into();
    }
    let wall: f64 = parts
        .iter()
        .map(|(_, d, _)| d["stats"]["wall_seconds"].as_f64().unwrap_or(0.0))
        .sum();
    out["stats"]["wall_seconds"] = wall.into();
    out["merged_from"] = parts
        .iter()
        .map(|(p, ..)| Value::from(p.display().to_string()))
        .collect::<Vec<_>>()
        .into();
    Ok(out)
}
