//! `.npz` output read back: the zip's entries parsed as `.npy` (header and data) by this test's
//! own reader, and checked against the JSON output of the same render.

mod common;

use common::repo_path;
use std::collections::BTreeMap;
use std::io::Read;
use std::process::Command;

/// One `.npy` array: its dtype, shape and raw little-endian data.
struct Array {
    descr: String,
    shape: Vec<usize>,
    data: Vec<u8>,
}

impl Array {
    fn f64s(&self) -> Vec<f64> {
        assert_eq!(self.descr, "<f8");
        self.data
            .chunks_exact(8)
            .map(|c| f64::from_le_bytes(c.try_into().unwrap()))
            .collect()
    }

    fn strings(&self) -> Vec<String> {
        let width: usize = self.descr.strip_prefix("<U").unwrap().parse().unwrap();
        self.data
            .chunks_exact(4 * width)
            .map(|c| {
                c.chunks_exact(4)
                    .map(|u| u32::from_le_bytes(u.try_into().unwrap()))
                    .take_while(|&u| u != 0)
                    .map(|u| char::from_u32(u).unwrap())
                    .collect()
            })
            .collect()
    }
}

/// Parse a version 1.0 `.npy` file as numpy's format description lays it out.
fn parse_npy(bytes: &[u8]) -> Array {
    assert_eq!(&bytes[..8], b"\x93NUMPY\x01\x00");
    let len = u16::from_le_bytes([bytes[8], bytes[9]]) as usize;
    assert_eq!((10 + len) % 64, 0, "data aligned to 64 bytes");
    let header = std::str::from_utf8(&bytes[10..10 + len]).unwrap();
    assert!(header.ends_with('\n'));
    assert!(header.contains("'fortran_order': False"));
    let field = |key: &str, open: char, close: char| {
        let at = header.find(key).unwrap() + key.len();
        let rest = &header[at..];
        let start = rest.find(open).unwrap() + 1;
        let end = start + rest[start..].find(close).unwrap();
        rest[start..end].to_string()
    };
    let descr = field("'descr':", '\'', '\'');
    let shape: Vec<usize> = field("'shape':", '(', ')')
        .split(',')
        .map(str::trim)
        .filter(|s| !s.is_empty())
        .map(|s| s.parse().unwrap())
        .collect();
    let data = bytes[10 + len..].to_vec();
    let item = if descr == "<f8" {
        8
    } else {
        4 * descr[2..].parse::<usize>().unwrap()
    };
    assert_eq!(data.len(), shape.iter().product::<usize>() * item);
    Array { descr, shape, data }
}

#[test]
fn npz_holds_the_result_with_its_axes_layers_and_units() {
    let dir = tempfile::tempdir().unwrap();
    let scene = repo_path("scenes/cornell-box.json");
    let (npz, json) = (dir.path().join("cb.npz"), dir.path().join("cb.json"));
    for out in [&npz, &json] {
        let o = Command::new(env!("CARGO_BIN_EXE_tprf"))
            .arg("render")
            .arg(&scene)
            .args(["--samples", "4", "--seed", "3", "--max-bounces", "2", "-o"])
            .arg(out)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    let mut zip = zip::ZipArchive::new(std::fs::File::open(&npz).unwrap()).unwrap();
    let mut arrays = BTreeMap::new();
    for i in 0..zip.len() {
        let mut entry = zip.by_index(i).unwrap();
        assert_eq!(entry.compression(), zip::CompressionMethod::Stored);
        let name = entry.name().strip_suffix(".npy").unwrap().to_string();
        let mut bytes = Vec::new();
        entry.read_to_end(&mut bytes).unwrap();
        arrays.insert(name, parse_npy(&bytes));
    }
    let names: Vec<&str> = arrays.keys().map(String::as_str).collect();
    assert_eq!(
        names,
        [
            "layer_names",
            "layers",
            "quantity",
            "time_edges_s",
            "total",
            "total_std_error",
            "units"
        ]
    );
    let doc: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let (h, w) = (
        doc["pixels"]["height"].as_u64().unwrap() as usize,
        doc["pixels"]["width"].as_u64().unwrap() as usize,
    );
    let t = doc["time_axis"]["count"].as_u64().unwrap() as usize;
    let per_pixel = |v: &serde_json::Value| -> Vec<f64> {
        v.as_array()
            .unwrap()
            .iter()
            .flat_map(|p| p.as_array().unwrap().iter().map(|x| x.as_f64().unwrap()))
            .collect()
    };
    // total: (H, W, T), the JSON's [pixel][bin] in row-major pixel order.
    assert_eq!(arrays["total"].shape, [h, w, t]);
    assert_eq!(arrays["total"].f64s(), per_pixel(&doc["total"]));
    assert_eq!(arrays["total_std_error"].shape, [h, w, t]);
    assert_eq!(
        arrays["total_std_error"].f64s(),
        per_pixel(&doc["total_std_error"])
    );
    // layers: (L, H, W, T) in the order layer_names gives.
    let layer_names = arrays["layer_names"].strings();
    assert_eq!(
        layer_names,
        ["bounce_0", "bounce_1", "bounce_2", "beyond_2"]
    );
    assert_eq!(arrays["layers"].shape, [4, h, w, t]);
    let layers = arrays["layers"].f64s();
    for (k, name) in layer_names.iter().enumerate() {
        let expected = per_pixel(&doc["layers"][name]);
        assert_eq!(
            &layers[k * h * w * t..(k + 1) * h * w * t],
            &expected[..],
            "{name}"
        );
    }
    // The time axis: T + 1 edges in seconds, evenly spaced from the JSON's start and width.
    let edges = arrays["time_edges_s"].f64s();
    assert_eq!(arrays["time_edges_s"].shape, [t + 1]);
    let (start, width) = (
        doc["time_axis"]["start_s"].as_f64().unwrap(),
        doc["time_axis"]["width_s"].as_f64().unwrap(),
    );
    for (i, e) in edges.iter().enumerate() {
        let expected = start + width * i as f64;
        assert!((e - expected).abs() <= 1e-9 * expected.abs(), "edge {i}");
    }
    // Units and quantity: 0-d string arrays.
    assert!(arrays["units"].shape.is_empty());
    let unit = arrays["units"].strings().remove(0);
    assert!(
        doc["units"]["values"].as_str().unwrap().starts_with(&unit),
        "{unit}"
    );
    assert!(arrays["quantity"].shape.is_empty());
    assert_eq!(
        arrays["quantity"].strings(),
        [doc["quantity"].as_str().unwrap()]
    );
}
