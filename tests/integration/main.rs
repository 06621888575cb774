//! The integration tests, one binary (one link of the crate instead of one per file): each
//! module is one concern, run end to end through the `pipesph` binary or the library on small
//! cases. `cargo test --test integration physics::` runs one module; docs/testing.md lists
//! them all.

mod common;

mod careless_user;
mod cli;
mod coupling;
mod coupling_layout;
mod disk_full;
mod fuzz_case;
mod health;
mod hostile_input;
mod open_boundary;
mod physics;
mod plot;
mod restart;
mod speed_accuracy;
mod sweep;
mod turbulence;
mod turbulent_reference;
mod wall_function;
