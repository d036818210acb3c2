//! Not part of the readers: left out of the fuzz build (see ../../lib.rs).
