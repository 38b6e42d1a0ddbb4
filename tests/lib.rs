//! Home of the workspace-level integration test binary (`tests/it`). This library is empty on purpose:
//! the package exists so that `cargo test --workspace` builds and runs `it`, which drives the `softpca`
//! binary and the libraries on the real reference data.
