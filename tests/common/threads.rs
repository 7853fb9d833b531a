//! Running a computation on a given number of threads, to check that results do not depend on
//! the thread count.

#![allow(dead_code)]

/// Runs `f` in a new rayon pool of `n` threads.
pub fn in_pool<T: Send>(n: usize, f: impl FnOnce() -> T + Send) -> T {
    rayon::ThreadPoolBuilder::new()
        .num_threads(n)
        .build()
        .unwrap()
        .install(f)
}
