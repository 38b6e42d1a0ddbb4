//! Workspace integration tests: one binary, one module per area.

mod attributes;
mod brdf;
mod common;
mod determinism;
mod concurrency;
mod editing;
mod hull;
mod pca;
mod sampling;
mod properties;
mod reach;
