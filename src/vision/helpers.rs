//! Persistent helper threads for the OpenCV work a frame splits across cores (corner detection
//! per grid cell).
//!
//! Why not a scoped thread per frame: OpenCV keeps state for every thread that enters
//! `parallel_for_` (its TLS slots, about 0.8 KB per thread) and frees it only when the process
//! exits, so two fresh threads per frame grew the heap by 1.6 KB a frame (heaptrack, 15 min of the
//! soak's sequence: 13.8 MB of the 16 MB the live heap gained). Threads that live as long as the
//! process pay that once.
use crossbeam_channel::{bounded, Sender};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::OnceLock;

type Job = Box<dyn FnOnce() + Send + 'static>;

struct Pool {
    tx: Sender<Job>,
}

/// The process's helpers: one fewer than the cores (the caller works too), at most 7.
fn pool() -> Option<&'static Pool> {
    static POOL: OnceLock<Option<Pool>> = OnceLock::new();
    POOL.get_or_init(|| {
        let helpers = std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1).clamp(1, 8) - 1;
        if helpers == 0 {
            return None;
        }
        // Bounded: a caller waits for a free slot instead of queueing without limit.
        let (tx, rx) = bounded::<Job>(4 * helpers);
        let mut started = 0;
        for i in 0..helpers {
            let rx = rx.clone();
            let spawned = std::thread::Builder::new().name(format!("cv-helper-{i}")).spawn(move || {
                for job in rx {
                    // A panicking job loses its own result (the caller sees it missing), not the helper.
                    let _ = catch_unwind(AssertUnwindSafe(job));
                }
            });
            match spawned {
                Ok(_) => started += 1,
                Err(e) => log::warn!("could not start an image helper thread ({e}); detecting with fewer"),
            }
        }
        (started > 0).then_some(Pool { tx })
    })
    .as_ref()
}

/// How many jobs `run_all` runs at once: the caller and the helpers.
pub fn parallelism() -> usize {
    std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1).clamp(1, 8)
}

/// Runs the jobs, the first on the calling thread and the others on the helpers, and returns their
/// results in the jobs' order. A job that panics gives `T::default()`. Jobs must not call
/// `run_all` themselves (a helper waiting on helpers could wait for ever).
pub fn run_all<T: Send + Default + 'static>(mut jobs: Vec<Box<dyn FnOnce() -> T + Send + 'static>>) -> Vec<T> {
    if jobs.is_empty() {
        return Vec::new();
    }
    let first = jobs.remove(0);
    let n = jobs.len();
    let (res_tx, res_rx) = bounded::<(usize, T)>(n.max(1));
    let mut inline = Vec::new();
    match pool() {
        Some(p) => {
            for (i, job) in jobs.into_iter().enumerate() {
                let res_tx = res_tx.clone();
                let boxed: Job = Box::new(move || {
                    let _ = res_tx.send((i, job()));
                });
                // A helper pool that has gone (cannot happen while the process lives) runs it here.
                if let Err(e) = p.tx.send(boxed) {
                    inline.push(e.into_inner());
                }
            }
        }
        None => {
            for (i, job) in jobs.into_iter().enumerate() {
                let res_tx = res_tx.clone();
                inline.push(Box::new(move || {
                    let _ = res_tx.send((i, job()));
                }));
            }
        }
    }
    drop(res_tx);
    let mut out: Vec<T> = (0..=n).map(|_| T::default()).collect();
    out[0] = catch_unwind(AssertUnwindSafe(first)).unwrap_or_default();
    for job in inline {
        let _ = catch_unwind(AssertUnwindSafe(job));
    }
    // Ends when every job has sent or dropped its sender (a panicked job drops it unwinding).
    for (i, r) in res_rx.iter() {
        out[i + 1] = r;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn results_come_back_in_the_jobs_order_and_a_panic_gives_the_default() {
        let jobs: Vec<Box<dyn FnOnce() -> Vec<u32> + Send>> = (0..5u32)
            .map(|i| {
                Box::new(move || {
                    if i == 3 {
                        panic!("job {i} fails");
                    }
                    vec![i; i as usize]
                }) as Box<dyn FnOnce() -> Vec<u32> + Send>
            })
            .collect();
        let out = run_all(jobs);
        assert_eq!(out, vec![vec![], vec![1], vec![2, 2], vec![], vec![4, 4, 4, 4]]);
    }

    /// The helpers are the same threads from one call to the next: no thread is started per call.
    #[test]
    fn helpers_are_reused_between_calls() {
        let mut seen = std::collections::HashSet::new();
        for _ in 0..20 {
            let jobs: Vec<Box<dyn FnOnce() -> Option<std::thread::ThreadId> + Send>> = (0..parallelism())
                .map(|_| Box::new(|| Some(std::thread::current().id())) as Box<dyn FnOnce() -> Option<std::thread::ThreadId> + Send>)
                .collect();
            seen.extend(run_all(jobs).into_iter().skip(1).flatten());
        }
        assert!(seen.len() < parallelism(), "{} helper threads over 20 calls", seen.len());
    }
}
