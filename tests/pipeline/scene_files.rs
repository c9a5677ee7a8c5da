//! Scene files: every built-in scene writes a complete file that reads back to the same file and
//! runs; faults are reported with the key, the value and the line.

use phasma::scene_file::SceneFile;

fn load_text(text: &str, sets: &[&str]) -> Result<SceneFile, String> {
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    SceneFile::from_text("test.toml", text, "test", &sets).map_err(|e| e.to_string())
}

fn load_err(text: &str, sets: &[&str]) -> String {
    match load_text(text, sets) {
        Ok(_) => panic!("expected an error from\n{text}"),
        Err(e) => e,
    }
}

#[test]
fn every_built_in_scene_round_trips_through_its_written_file() {
    for (name, _) in phasma::scenes::BUILT_IN {
        let mut file = SceneFile::built_in(name).expect("built-in scene");
        let text = file.to_toml();
        assert!(text.contains(&format!("scene = \"{name}\"")), "{text}");
        // Every section is present and commented.
        for section in [
            "[setup]",
            "[hydro]",
            "[shock]",
            "[eos]",
            "[time]",
            "[output]",
            "[[render]]",
        ] {
            assert!(text.contains(section), "{name}: no {section} in\n{text}");
        }
        let mut again = load_text(&text, &[]).unwrap_or_else(|e| panic!("{name}: {e}\n{text}"));
        assert_eq!(
            again.to_toml(),
            text,
            "{name}: the written file does not read back the same"
        );
    }
}

#[test]
fn every_built_in_scene_runs_from_its_written_file() {
    // Small versions, so the whole matrix takes seconds.
    let small: &[(&str, &[&str])] = &[
        ("sod", &["setup.nx_left=24", "time.t_end=0.01"]),
        ("sedov", &["setup.nx=16", "time.t_end=0.002"]),
        ("kelvin-helmholtz", &["setup.n=32", "time.t_end=0.01"]),
        // The discs' files hold a [[setup.planet]] list and a [sinks] section.
        ("planet-disc", &["setup.n=1000", "time.t_end=0.05"]),
        ("dusty-disc", &["setup.n=1000", "time.t_end=0.05"]),
        ("warp", &["setup.n=1000", "time.t_end=2.0"]),
        // Self-gravity: the file holds a [gravity] section.
        ("freefall", &["setup.n=10", "time.t_end=0.2"]),
        ("evrard", &["setup.n=10", "time.t_end=0.1"]),
        // Cooling: the file holds a [cooling] section.
        ("cooling-box", &["setup.nx=12", "time.t_end=1.0"]),
    ];
    for (name, sets) in small {
        let dir = crate::common::fresh_dir(&format!("written-{name}"));
        let mut file = SceneFile::built_in(name).unwrap();
        let path = dir.join(format!("{name}.toml"));
        std::fs::write(&path, file.to_toml()).unwrap();
        let mut all: Vec<&str> = sets.to_vec();
        all.push("output.movie=false");
        let summary = crate::common::run(path.to_str().unwrap(), &all, &dir.join("out"));
        assert_eq!(summary.json["scene"], *name);
        assert!(summary.frames >= 2, "{name}: {} frames", summary.frames);
        assert!(summary.json["steps"].as_u64().unwrap() > 0);
    }
}

#[test]
fn a_minimal_file_takes_every_default() {
    let mut f = load_text("scene = \"sedov\"\n", &[]).unwrap();
    let mut d = SceneFile::built_in("sedov").unwrap();
    assert_eq!(f.to_toml(), d.to_toml());
    assert_eq!(f.scene.dimension(), 3);
}

#[test]
fn set_overrides_any_key() {
    let f = load_text(
        "scene = \"sod\"\n[time]\nt_end = 0.1\n",
        &["time.t_end=0.05", "setup.dimension=3", "hydro.kernel=cubic"],
    )
    .unwrap();
    assert_eq!(f.scene.t_end(), 0.05);
    assert_eq!(f.scene.dimension(), 3);
    // The 3D tube adds a column-density render to the 1D profiles.
    assert!(f.renders.iter().any(|r| r.name == "column"));
}

#[test]
fn the_last_set_of_a_key_wins() {
    let f = load_text("scene = \"sod\"\n", &["time.t_end=0.3", "time.t_end=0.05"]).unwrap();
    assert_eq!(f.scene.t_end(), 0.05);
}

#[test]
fn an_unknown_key_names_the_key_the_line_and_a_near_miss() {
    let text = "scene = \"sod\"\n\n[hydro]\nkernal = \"cubic\"\n";
    let e = load_err(text, &[]);
    assert_eq!(
        e,
        "test.toml line 4: unknown key 'hydro.kernal' (did you mean 'kernel'? keys here: hfact, kernel)"
    );
    let e = load_err("scene = \"sod\"\n", &["shock.alpha=1"]);
    assert!(
        e.starts_with("--set shock.alpha=1: unknown key 'shock.alpha' (did you mean 'alpha_u'?"),
        "{e}"
    );
    let e = load_err("scene = \"sod\"\n[setpu]\nnx_left = 3\n", &[]);
    assert!(
        e.starts_with("test.toml line 2: unknown key 'setpu'"),
        "{e}"
    );
}

#[test]
fn an_empty_render_list_means_no_renders() {
    // The scene file's own comment says how: `render = []`, in the file or with --set.
    let f = load_text("scene = \"sod\"\nrender = []\n", &[]).unwrap();
    assert!(f.renders.is_empty());
    let mut f = load_text("scene = \"sod\"\n", &["render=[]"]).unwrap();
    assert!(f.renders.is_empty());
    // The written file (beside the outputs, and in snapshots for restarts) keeps it so.
    let again = load_text(&f.to_toml(), &[]).unwrap();
    assert!(again.renders.is_empty(), "{}", f.to_toml());
    // Without any [[render]] tables, the scene's defaults.
    let f = load_text("scene = \"sod\"\n", &[]).unwrap();
    assert!(!f.renders.is_empty());
    let e = load_err("scene = \"sod\"\nrender = 3\n", &[]);
    assert!(e.contains("render = [] for none"), "{e}");
}

#[test]
fn a_value_given_to_a_section_says_it_is_a_section() {
    // `--set setup=5` used to answer "did you mean 'setup'?".
    let e = load_err("scene = \"sod\"\n", &["setup=5"]);
    assert!(
        e.starts_with(
            "--set setup=5: unknown key 'setup' ('setup' is a section of keys, not a value: set one of them, such as 'setup."
        ),
        "{e}"
    );
}

#[test]
fn a_wrong_type_names_the_key_the_value_and_the_line() {
    let text = "scene = \"sod\"\n[shock]\nswitch = true\nalpha_max = \"high\"\n";
    let e = load_err(text, &[]);
    assert_eq!(
        e,
        "test.toml line 4: shock.alpha_max = \"high\": expected a number"
    );
    let e = load_err("scene = \"sod\"\n[setup]\nnx_left = 64.5\n", &[]);
    assert_eq!(
        e,
        "test.toml line 3: setup.nx_left = 64.5: expected a whole number"
    );
    let e = load_err("scene = \"sod\"\n[hydro]\nkernel = \"gaussian\"\n", &[]);
    assert_eq!(
        e,
        "test.toml line 3: hydro.kernel = \"gaussian\": unknown value: must be one of cubic, quintic, wendland-c4"
    );
}

#[test]
fn an_out_of_range_value_names_the_range() {
    let text = "scene = \"sod\"\n[time]\nt_end = 0.2\ncourant = 1.5\n";
    let e = load_err(text, &[]);
    assert_eq!(
        e,
        "test.toml line 4: time.courant = 1.5: out of range: must be in (0, 1]"
    );
    let e = load_err("scene = \"sod\"\n", &["setup.nx_left=2"]);
    assert_eq!(
        e,
        "--set setup.nx_left=2: setup.nx_left = 2: out of range: must be a whole number in [8, 100000]"
    );
    let e = load_err("scene = \"sedov\"\n", &["render.0.extent=[0, inf, 0, 1]"]);
    assert_eq!(
        e,
        "--set render.0.extent=[0, inf, 0, 1]: render.0.extent = [0, inf, 0, 1]: every element must be finite"
    );
    let e = load_err("scene = \"sod\"\n", &["setup.dimension=2"]);
    assert_eq!(e, "setup.dimension: sod runs in 1D or 3D only, not 2D");
}

#[test]
fn every_fault_is_reported_at_once_and_syntax_errors_name_the_line() {
    let text = "scene = \"sod\"\n[time]\ncourant = 0\nforce = -1\n";
    let e = load_err(text, &[]);
    assert_eq!(e.lines().count(), 2, "{e}");
    let e = load_err("scene = \"sod\"\n[time\n", &[]);
    assert!(e.starts_with("test.toml line 2:"), "{e}");
    let e = load_err("[time]\nt_end = 1\n", &[]);
    assert!(e.contains("needs a line scene = \"NAME\""), "{e}");
}
