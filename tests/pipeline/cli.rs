//! The `phasma` binary: listing and writing scenes, running a written scene file with --set,
//! errors on stderr with a failing exit code, and `phasma movie`.

use crate::common::fresh_dir;
use std::process::{Command, Output};

fn phasma(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_phasma"))
        .args(args)
        .output()
        .expect("run phasma")
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

#[test]
fn scenes_lists_every_built_in_scene_with_a_description() {
    let o = phasma(&["scenes"]);
    assert!(o.status.success());
    let text = stdout(&o);
    for (name, what) in phasma::scenes::BUILT_IN {
        assert!(text.contains(name) && text.contains(what), "{text}");
    }
}

#[test]
fn a_written_scene_file_runs_from_the_command_line() {
    let dir = fresh_dir("cli-write");
    let file = dir.join("sod.toml");
    let o = phasma(&["scenes", "--write", "sod", "-o", file.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = dir.join("out");
    let o = phasma(&[
        "--quiet",
        "run",
        file.to_str().unwrap(),
        "--set",
        "time.t_end=0.02",
        "--set",
        "output.render_every=0.01",
        "--threads",
        "1",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stdout(&o).contains("L1_density"), "{}", stdout(&o));
    // Frames at t = 0, 0.01, 0.02 for each of the three profiles; a movie of each.
    assert_eq!(
        phasma::output::movie::frames(&out, "density")
            .unwrap()
            .len(),
        3
    );
    assert!(out.join("density.apng").exists() || out.join("density.mp4").exists());
    // The stored scene file is the written one with the overrides applied.
    let stored = std::fs::read_to_string(out.join("sod.toml")).unwrap();
    assert!(stored.contains("t_end = 0.02"), "{stored}");

    // `phasma movie` remakes a movie from the frames, here forced to an animated PNG.
    let o = phasma(&[
        "movie",
        out.join("velocity").to_str().unwrap(),
        "--apng",
        "--fps",
        "5",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stdout(&o).contains("3 frames, animated PNG"),
        "{}",
        stdout(&o)
    );
}

#[test]
fn a_bad_scene_file_fails_before_running_with_the_message_on_stderr() {
    let dir = fresh_dir("cli-bad");
    let file = dir.join("bad.toml");
    std::fs::write(&file, "scene = \"sod\"\n[time]\nt_end = -1\n").unwrap();
    let out = dir.join("out");
    let o = phasma(&["run", file.to_str().unwrap(), "-o", out.to_str().unwrap()]);
    assert!(!o.status.success());
    let text = stderr(&o);
    assert!(
        text.contains(&format!(
            "phasma: {} line 3: time.t_end = -1: out of range: must be > 0",
            file.display()
        )),
        "{text}"
    );
    assert!(!out.exists(), "nothing is written when the scene is bad");
    let o = phasma(&["run", "no-such-scene"]);
    assert!(!o.status.success());
    assert!(
        stderr(&o).contains(
            "unknown scene 'no-such-scene' (built-in scenes: sod, sedov, kelvin-helmholtz, disc, planet-disc, dusty-disc, warp, dustybox, dustywave, freefall, polytrope, evrard, plummer, cloud-collapse, cooling-box, dustyshock)"
        ),
        "{}",
        stderr(&o)
    );
}

#[cfg(feature = "rerun")]
#[test]
fn streaming_to_a_viewer_that_is_not_there_is_an_error_not_a_hang() {
    let dir = fresh_dir("cli-connect");
    let o = phasma(&[
        "--quiet",
        "run",
        "sod",
        "--rerun-connect",
        "127.0.0.1:9",
        "-o",
        dir.to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    assert!(
        stderr(&o).contains("no rerun viewer is listening at 127.0.0.1:9"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn render_list_prints_the_header_and_the_arrays_of_a_dump() {
    let dump = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/phantom-dumps/sod_nx32_00020");
    let o = phasma(&["render", "--list", dump.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = stdout(&o);
    for want in [
        "PHANTOM full dump, little-endian, default real*8",
        "particles: 16416 gas, 4320 boundary",
        "  time = 0.20000000000000023",
        "  hfact = 1",
        "block 1 (20736 entries):",
        "  itype            int*1 × 20736",
        "  h                real*4 × 20736",
    ] {
        assert!(text.contains(want), "no '{want}' in\n{text}");
    }
}

/// `phasma render` of a PHANTOM dump with the GPU adapters hidden (PHASMA_HIDE_GPU=1): `auto`
/// draws on the CPU and says so in one line, `gpu` is an error naming the cause.
#[test]
fn render_backends_fall_back_or_fail_without_a_gpu() {
    let dump = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/phantom-dumps/sedov_n10560_00000");
    let out = fresh_dir("cli-backend");
    let run = |backend: &str| {
        Command::new(env!("CARGO_BIN_EXE_phasma"))
            .args([
                "render",
                dump.to_str().unwrap(),
                "--no-movie",
                "--backend",
                backend,
            ])
            .args(["-o", out.join(backend).to_str().unwrap()])
            .env("PHASMA_HIDE_GPU", "1")
            .env("RUST_LOG", "info")
            .output()
            .expect("run phasma")
    };
    let auto = run("auto");
    assert!(auto.status.success(), "{}", stderr(&auto));
    let says: Vec<_> = stderr(&auto)
        .lines()
        .filter(|l| l.contains("using the CPU renderer"))
        .map(str::to_string)
        .collect();
    assert_eq!(says.len(), 1, "{}", stderr(&auto));
    assert!(says[0].contains("hidden"), "{}", says[0]);
    assert!(out.join("auto/column_00000.png").exists());
    let gpu = run("gpu");
    assert!(!gpu.status.success());
    assert!(
        stderr(&gpu).contains("no usable GPU") && stderr(&gpu).contains("hidden"),
        "{}",
        stderr(&gpu)
    );
    let bad = phasma(&["render", dump.to_str().unwrap(), "--backend", "tpu"]);
    assert!(!bad.status.success());
    assert!(stderr(&bad).contains("tpu"), "{}", stderr(&bad));
}

/// With an adapter (lavapipe in CI), `--backend gpu` renders and names the adapter.
#[test]
fn render_on_the_gpu_names_its_adapter() {
    let dump = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/phantom-dumps/sedov_n10560_00000");
    let out = fresh_dir("cli-gpu");
    let o = Command::new(env!("CARGO_BIN_EXE_phasma"))
        .args([
            "render",
            dump.to_str().unwrap(),
            "--no-movie",
            "--backend",
            "gpu",
        ])
        .args(["-o", out.to_str().unwrap()])
        .env("RUST_LOG", "info")
        .output()
        .expect("run phasma");
    let err = stderr(&o);
    if !o.status.success() && err.contains("no usable GPU") {
        let required = std::env::var("PHASMA_REQUIRE_GPU").is_ok_and(|v| v == "1");
        assert!(!required, "PHASMA_REQUIRE_GPU=1 but: {err}");
        eprintln!("skipped: no GPU adapter");
        return;
    }
    assert!(o.status.success(), "{err}");
    assert!(err.contains("GPU renderer:"), "{err}");
    assert!(out.join("column_00000.png").exists());
}

#[test]
fn a_dust_method_outside_its_range_warns_once_naming_the_criterion_and_the_cure() {
    let dir = fresh_dir("cli-dust-advice");
    let o = phasma(&[
        "run",
        "dustywave",
        "-o",
        dir.to_str().unwrap(),
        "--set",
        "dust.method=\"two-fluid\"",
        "--set",
        "time.t_end=0.05",
        "--set",
        "output.render_every=0",
        "--set",
        "output.movie=false",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = stderr(&o);
    let lines: Vec<&str> = text
        .lines()
        .filter(|l| l.contains("two-fluid dust needs the stopping length resolved, h < c_s t_s"))
        .collect();
    // Every particle is outside from the start (K = 1000: c_s t_s = 5e-4, h = 7.8e-3): one
    // warning, not one per step.
    assert_eq!(lines.len(), 1, "{text}");
    assert!(lines[0].contains("100.0% of the particles") && lines[0].contains("one-fluid"));
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    let dust = &summary["dust"];
    assert_eq!(dust["method"], "two-fluid");
    assert_eq!(dust["validity"]["largest_fraction_outside"], 1.0);
    assert!(
        dust["validity"]["advice"]
            .as_str()
            .unwrap()
            .contains("h < c_s t_s")
    );
    // The default one-fluid wave is inside its range: no warning, no advice.
    let o = phasma(&[
        "run",
        "dustywave",
        "-o",
        dir.to_str().unwrap(),
        "--set",
        "time.t_end=0.05",
        "--set",
        "output.render_every=0",
        "--set",
        "output.movie=false",
    ]);
    assert!(o.status.success());
    assert!(!stderr(&o).contains("WARN"), "{}", stderr(&o));
}

#[test]
fn bad_dust_options_are_errors_naming_the_key() {
    let cases: [(&[&str], &str); 4] = [
        (
            &["--set", "setup.dust_to_gas=[1.0, 0.5]"],
            "setup.dust_to_gas has 2 entries but the drag law's list (dust.k_drag) has 1",
        ),
        (
            &[
                "--set",
                "dust.method=\"two-fluid\"",
                "--set",
                "dust.k_drag=[1, 2]",
                "--set",
                "setup.dust_to_gas=[0.5, 0.5]",
            ],
            "dust.method = \"two-fluid\" takes one grain species, got 2",
        ),
        (
            &["--set", "dust.k_drag=[-1]"],
            "dust.k_drag = [-1]: out of range",
        ),
        (
            &["--set", "time.timestepping=\"individual\""],
            "time.timestepping = \"individual\" does not evolve dust",
        ),
    ];
    for (sets, message) in cases {
        let mut args = vec!["run", "dustywave", "--set", "time.t_end=0.01"];
        args.extend_from_slice(sets);
        let o = phasma(&args);
        assert!(!o.status.success(), "{sets:?}");
        assert!(stderr(&o).contains(message), "{sets:?}: {}", stderr(&o));
    }
}

/// A device or pipe given as a dump is refused at once, naming it (it would be read forever).
#[test]
fn render_refuses_a_file_that_is_not_a_regular_file() {
    let out = fresh_dir("cli-dev-zero");
    let o = phasma(&["render", "/dev/zero", "-o", out.to_str().unwrap()]);
    assert!(!o.status.success());
    let err = stderr(&o);
    assert!(
        err.contains("/dev/zero") && err.contains("not a regular file"),
        "{err}"
    );
}

/// Resolutions inside the options' ranges that the machine cannot hold are refused before
/// anything is allocated, naming the options and the estimate (they used to panic with
/// "capacity overflow", abort allocating terabytes or be killed for memory).
#[test]
fn a_set_up_too_large_for_the_machine_is_refused_naming_its_options() {
    let dir = crate::common::fresh_dir("too-large");
    for (args, names) in [
        (
            &[
                "sod",
                "--set",
                "setup.nx_left=32",
                "--set",
                "setup.left_density=1e-300",
            ][..],
            "setup.left_density = 1e-300",
        ),
        (
            &["sod", "--set", "setup.right_density=1e10"][..],
            "setup.right_density = 1e10",
        ),
        (
            &["sedov", "--set", "setup.nx=10000"][..],
            "setup.nx = 10000",
        ),
        (
            &["kelvin-helmholtz", "--set", "setup.n=20000"][..],
            "setup.n = 20000",
        ),
        (
            &["disc", "--set", "setup.n=100000000"][..],
            "setup.n = 100000000",
        ),
    ] {
        let mut all = vec!["run"];
        all.extend_from_slice(args);
        let out = dir.join(args[0]);
        all.extend(["-o", out.to_str().unwrap()]);
        let o = phasma(&all);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(1), "{args:?}: {err}");
        assert!(
            err.contains(names) && err.contains("particles"),
            "{args:?}: {err}"
        );
        assert!(!err.contains("panicked"), "{err}");
    }
}

/// Values that would never finish or would fill the disk are refused before the run, naming
/// the option: too many threads, a Courant number or t_end past any step budget, a cadence of
/// billions of files.
#[test]
fn runs_that_cannot_finish_are_refused_naming_the_option() {
    let dir = crate::common::fresh_dir("cannot-finish");
    for (sets, names) in [
        (&["--threads", "100000"][..], "--threads 100000"),
        (&["--set", "threads=4096"][..], "threads = 4096"),
        (&["--set", "time.courant=1e-300"][..], "time.max_steps"),
        (&["--set", "time.t_end=1e308"][..], "time.t_end = 1e308"),
        (
            &["--set", "output.dump_every=1e-300"][..],
            "output.dump_every = 1e-300",
        ),
    ] {
        let out = dir.join(sets.join("").replace(['.', '=', '-'], ""));
        let mut all = vec!["--quiet", "run", "sod"];
        all.extend_from_slice(sets);
        all.extend(["-o", out.to_str().unwrap()]);
        let t0 = std::time::Instant::now();
        let o = phasma(&all);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(1), "{sets:?}: {err}");
        assert!(err.contains(names), "{sets:?}: {err}");
        assert!(
            t0.elapsed().as_secs() < 30,
            "{sets:?} took {:?}",
            t0.elapsed()
        );
    }
}
