//! Integration tests of the `swarm` package.
//!
//! Each module is one area; `util` runs the binary in temporary directories.

mod bad_input;
mod behaviour;
mod cli;
mod mutual;
mod precision;
mod render;
mod resume;
mod seed;
mod sweep;
mod util;
mod zoo;
