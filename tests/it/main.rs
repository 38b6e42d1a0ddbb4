//! Workspace integration tests: one binary, one module per area.

mod attributes;
mod brdf;
mod cli;
mod common;
mod concurrency;
mod determinism;
mod editing;
mod hull;
mod library;
mod look;
mod pca;
mod properties;
mod reach;
mod report;
mod sampling;
