//! Integration tests of the `swarm` package.
//!
//! Each module is one area; `util` runs the binary in temporary directories, and `oracle` is
//! a plain scalar stepper of the model that the engine is checked against.

mod bad_input;
mod behaviour;
mod bodies;
mod cli;
mod engine;
mod extend;
mod external;
mod fuzz_cli;
mod hostile;
mod mutual;
mod oracle;
mod ports;
mod precision;
mod render;
mod resume;
mod seed;
mod serve;
mod sweep;
mod tidy;
mod util;
mod vehicles;
mod zoo;
