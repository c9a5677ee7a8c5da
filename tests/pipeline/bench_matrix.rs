//! `phasma bench matrix --quick`: the command runs, its CSV has every row with finite positive
//! numbers where they apply, and its charts decode as PNGs.

use crate::common::fresh_dir;
use std::process::Command;

#[test]
fn the_quick_matrix_writes_finite_results_and_charts() {
    let dir = fresh_dir("bench-matrix");
    let out = Command::new(env!("CARGO_BIN_EXE_phasma"))
        .args([
            "--quiet",
            "bench",
            "matrix",
            "--quick",
            "--threads",
            "2",
            "-o",
        ])
        .arg(&dir)
        .output()
        .expect("phasma runs");
    assert!(
        out.status.success(),
        "bench matrix failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let csv = std::fs::read_to_string(dir.join("results.csv")).unwrap();
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|&h| h == name).unwrap();
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    let positive = |row: &[&str], name: &str| {
        let v: f64 = row[col(name)]
            .parse()
            .unwrap_or_else(|_| panic!("{name} = '{}' in {row:?}", row[col(name)]));
        assert!(v.is_finite() && v > 0.0, "{name} = {v} in {row:?}");
    };
    let (mut solver, mut render, mut gpu) = (0, 0, 0);
    for row in &rows {
        assert_eq!(row.len(), header.len(), "{row:?}");
        for name in [
            "wall_seconds",
            "updates_per_second",
            "ns_per_update",
            "error",
        ] {
            positive(row, name);
        }
        match row[col("kind")] {
            "solver" => {
                solver += 1;
                for name in ["updates", "peak_bytes", "steps"] {
                    positive(row, name);
                }
            }
            "render" => {
                render += 1;
                gpu += usize::from(row[col("backend")] == "gpu");
                let m: f64 = row[col("mass_error")].parse().unwrap();
                assert!((0.0..1e-2).contains(&m), "mass error {m}");
            }
            other => panic!("kind {other}"),
        }
    }
    // 4 scenes × 3 resolutions × 3 kernels × 2 modes, less the 6 Kelvin–Helmholtz references, and
    // the dusty wave for each dust method × 3 resolutions × 3 kernels (global step only), and the
    // polytrope for 3 opening angles × 2 resolutions;
    // 2 particle counts × (2 sizes × 2 modes − the exact reference) on the CPU, and where there
    // is a GPU adapter (lavapipe in CI) 2 × 2 × 2 on it.
    let required = std::env::var("PHASMA_REQUIRE_GPU").is_ok_and(|v| v == "1");
    assert!(gpu == 8 || (gpu == 0 && !required), "{gpu} GPU rows");
    assert_eq!((solver, render - gpu), (90, 6));
    for chart in [
        "pareto_sod-1d.png",
        "pareto_sod-3d.png",
        "pareto_sedov-3d.png",
        "pareto_kelvin-helmholtz.png",
        "pareto_dustywave-one-fluid.png",
        "pareto_dustywave-two-fluid.png",
        "pareto_polytrope.png",
        "pareto_renderer.png",
        "cost_per_update.png",
    ] {
        let img = image::open(dir.join(chart)).unwrap_or_else(|e| panic!("{chart}: {e}"));
        assert_eq!((img.width(), img.height()), (1000, 750), "{chart}");
    }
    assert!(
        std::fs::read_to_string(dir.join("tables.md"))
            .unwrap()
            .contains("| sod-3d |")
    );
}
