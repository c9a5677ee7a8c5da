//! Tests of what a user touches: scene files, a run's outputs, snapshots and restarts, the rerun
//! recording and interrupting a run.

mod bench_matrix;
mod cli;
mod common;
mod figures;
mod folders;
mod fuzzing;
mod interrupt;
mod other_codes;
mod phantom_dumps;
mod recording;
mod render_command;
mod restarts;
mod runs;
mod scene_files;
mod snapshots;
mod soak;
mod summaries;
