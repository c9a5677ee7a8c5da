//! The rerun recording holds the renders, the particles and the diagnostics, one row per frame or
//! step, on the run's timelines.

use crate::common::fresh_dir;
use phasma::pipeline::RunRequest;
use std::collections::BTreeMap;
use std::sync::atomic::AtomicBool;

#[cfg(feature = "rerun")]
fn rows_per_entity(path: &std::path::Path) -> BTreeMap<String, usize> {
    use rerun::external::re_log_encoding::DecoderApp;
    use rerun::log::{Chunk, LogMsg};
    let reader = std::io::BufReader::new(std::fs::File::open(path).unwrap());
    let mut rows = BTreeMap::new();
    for msg in DecoderApp::decode_eager(reader).unwrap() {
        if let LogMsg::ArrowMsg(store, arrow) = msg.unwrap() {
            if !store.is_recording() {
                continue;
            }
            let chunk = Chunk::from_arrow_msg(&arrow).unwrap();
            *rows.entry(chunk.entity_path().to_string()).or_default() += chunk.num_rows();
        }
    }
    rows
}

#[cfg(feature = "rerun")]
#[test]
fn the_recording_holds_every_frame_the_particles_and_the_diagnostics() {
    let dir = fresh_dir("rerun");
    let rrd = dir.join("sod.rrd");
    let stop = AtomicBool::new(false);
    let summary = phasma::pipeline::run(
        &RunRequest {
            scene: "sod".into(),
            sets: crate::common::SMALL_SOD
                .iter()
                .map(|s| s.to_string())
                .chain(["output.movie=false".to_string()])
                .collect(),
            out: Some(dir.clone()),
            threads: Some(2),
            rerun_file: Some(rrd.clone()),
            ..RunRequest::default()
        },
        &stop,
    )
    .unwrap();
    let rows = rows_per_entity(&rrd);
    let frames = summary.frames;
    assert_eq!(frames, 6);
    for name in ["density", "velocity", "pressure"] {
        assert_eq!(
            rows.get(&format!("/renders/{name}")),
            Some(&frames),
            "{rows:?}"
        );
    }
    assert_eq!(rows.get("/particles"), Some(&frames), "{rows:?}");
    let ev_rows = summary.json["outputs"]["ev_rows"].as_u64().unwrap() as usize;
    for scalar in phasma::output::recording::SCALARS {
        assert_eq!(
            rows.get(&format!("/diagnostics/{scalar}")),
            Some(&ev_rows),
            "{rows:?}"
        );
    }
}

#[cfg(not(feature = "rerun"))]
#[test]
fn without_rerun_asking_for_a_recording_is_an_error() {
    let dir = fresh_dir("rerun-missing");
    let stop = AtomicBool::new(false);
    let e = phasma::pipeline::run(
        &RunRequest {
            scene: "sod".into(),
            out: Some(dir.clone()),
            rerun_file: Some(dir.join("x.rrd")),
            ..RunRequest::default()
        },
        &stop,
    )
    .map(|_| ())
    .unwrap_err();
    assert!(e.contains("without rerun support"), "{e}");
    let _: BTreeMap<String, usize> = BTreeMap::new();
}

/// Runs the small Sod tube streaming to `addr`.
#[cfg(feature = "rerun")]
fn stream_to(addr: &str, dir: &std::path::Path) -> Result<phasma::pipeline::RunSummary, String> {
    let stop = AtomicBool::new(false);
    phasma::pipeline::run(
        &RunRequest {
            scene: "sod".into(),
            sets: crate::common::SMALL_SOD
                .iter()
                .map(|s| s.to_string())
                .chain(["output.movie=false".to_string()])
                .collect(),
            out: Some(dir.to_path_buf()),
            threads: Some(2),
            rerun_connect: Some(Some(addr.into())),
            ..RunRequest::default()
        },
        &stop,
    )
}

#[cfg(feature = "rerun")]
#[test]
fn a_viewer_that_drops_the_stream_costs_the_run_nothing() {
    // A "viewer" that takes each connection and closes it at once.
    let listener = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let addr = listener.local_addr().unwrap().to_string();
    std::thread::spawn(move || {
        for c in listener.incoming() {
            drop(c);
        }
    });
    let dir = fresh_dir("rerun-dropped");
    let summary = stream_to(&addr, &dir).unwrap();
    assert_eq!(summary.frames, 6);
    assert!(dir.join("summary.json").exists());
}

#[cfg(feature = "rerun")]
#[test]
fn a_viewer_address_that_is_not_one_is_named() {
    let dir = fresh_dir("rerun-address");
    for (addr, says) in [
        ("notahost:abc", "'abc' is not a port number"),
        ("localhost", "no port"),
        (
            "no-such-host.invalid:9876",
            "cannot resolve the host 'no-such-host.invalid'",
        ),
    ] {
        let e = stream_to(addr, &dir).map(|_| ()).unwrap_err();
        assert!(e.contains(says), "{addr}: {e}");
    }
}
