//! The examples of [`lifedrive_dp`], in a package of their own: Cargo builds a package's
//! dev-dependencies for its examples, so examples inside `lifedrive-dp` would build criterion,
//! nalgebra and proptest (its benchmarks' and tests' dependencies) before running. Here they
//! need only the engine:
//!
//! ```sh
//! cargo run --release -p lifedrive-dp-examples --example dpm_hev   # DPM's HEV, every method
//! cargo run --release -p lifedrive-dp-examples --example two_tank  # DPM's two-tank benchmark
//! cargo run --release -p lifedrive-dp-examples --example lq        # against Riccati
//! cargo run --release -p lifedrive-dp-examples --example hev_soc   # a hybrid's state of charge
//! cargo run --release -p lifedrive-dp-examples --example profile -- digest  # bits of every method
//! ```
//!
//! `profile` is also the fixed workload for instruction counts (`valgrind --tool=callgrind
//! target/release/examples/profile two_tank 10 1`).
//!
//! The library itself is empty; `dpm_hev/model.rs` is shared with `lifedrive-dp`'s
//! `tests/dpm_hev.rs`.
#![forbid(unsafe_code)]
