//! Visible test skips, shared by every crate's tests.
//!
//! A test that needs something the machine may lack (the reference data, a GPU adapter, a CPU
//! feature) asks here instead of returning early in silence:
//!
//! - [`data_or_skip`] (the reference data): a missing data folder **fails** the test unless
//!   `SOFTPCA_ALLOW_SKIP=1` is set, so `cargo test --workspace --release` on a machine that has
//!   the data runs everything, and a machine without it must opt in to skipping;
//! - [`announce`] (GPU, CPU features, anything that may be absent by design): prints the skip.
//!
//! Every skip is written straight to the process' standard error with
//! [`std::io::Write`] on [`std::io::stderr`], not with `eprintln!`: libtest captures only the print
//! macros, so the line `SKIPPED <test>: <reason>` shows in the test output even for a test that
//! reports `ok`.

use std::io::Write;
use std::path::PathBuf;

/// Environment variable that lets tests skip when the reference data is absent (`1` to allow).
pub const ALLOW_SKIP_ENV: &str = "SOFTPCA_ALLOW_SKIP";

/// Whether `SOFTPCA_ALLOW_SKIP` is set to `1` (or `true`).
pub fn skips_allowed() -> bool {
    std::env::var(ALLOW_SKIP_ENV)
        .map(|v| v == "1" || v.eq_ignore_ascii_case("true"))
        .unwrap_or(false)
}

/// The running test's name (libtest names each test's thread after it), else `"test"`.
pub fn current_test() -> String {
    std::thread::current()
        .name()
        .filter(|n| *n != "main")
        .unwrap_or("test")
        .to_string()
}

/// Print `SKIPPED <test>: <reason>` past libtest's output capture, `<test>` being the running
/// test ([`current_test`]).
pub fn announce(reason: &str) {
    let test = current_test();
    let mut e = std::io::stderr().lock();
    // A failed write to stderr leaves nothing better to do.
    let _ = writeln!(e, "SKIPPED {test}: {reason}");
}

/// The reference data folder. When it is missing: with `SOFTPCA_ALLOW_SKIP=1`, announces the skip
/// and returns `None`; otherwise panics (the test fails and says how to skip on purpose).
pub fn data_or_skip() -> Option<PathBuf> {
    match crate::data::data_dir() {
        Ok(d) => Some(d),
        Err(e) => {
            if skips_allowed() {
                announce(&format!("reference data missing ({e})"));
                None
            } else {
                panic!(
                    "reference data missing ({e}); set {ALLOW_SKIP_ENV}=1 to skip the \
                     tests that need it"
                )
            }
        }
    }
}
