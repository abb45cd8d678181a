//! regseg: build, review and evaluate Referring Navigable Region datasets: the CLI (one
//! file per subcommand in `cli`) over the crates under `crates/` (ARCHITECTURE.md).

pub mod cli;

/// mimalloc for every Rust allocation: opening a project allocates and frees a few
/// hundred thousand small strings, which glibc's allocator spent a quarter of the time on.
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;
