//! Benchmarks as a library: the cases of `volwb bench` ([`cases`]), their
//! interleaved timing and the measurements beside it ([`run`]), summaries of
//! frame times ([`summary`]), the JSON records of `bench` and `converge`
//! ([`record`]) and step-convergence sweeps ([`converge`]).
//!
//! The CLI parses arguments, calls these and prints what they return; the
//! workbench's convergence window calls [`converge::run_sweep`]. Nothing here
//! prints or knows about command-line flags.

pub mod cases;
pub mod converge;
pub mod record;
pub mod run;
pub mod summary;

pub use cases::{BenchCase, CaseError, CaseLists, VaryAxis};
pub use record::{BenchRecord, ConvergeRecord, FrameKeys};
pub use run::{NaiveComparison, Upload, measure_case, time_interleaved, upload, vs_naive};
pub use summary::{FrameSamples, Summary};
