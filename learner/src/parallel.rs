//! Work spread over threads without changing results: items are mapped by index and gathered in
//! order, so what a run computes never depends on how many threads computed it.

use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};

/// The threads to use when the user does not say: the cores this process may run on.
pub fn available_threads() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}

/// `f` over every item on up to `threads` scoped threads, results in item order. Items are
/// handed out one at a time (work stealing from a counter), so unequal items balance out.
pub fn par_map<T: Send, R: Send>(
    threads: usize,
    items: Vec<T>,
    f: impl Fn(T) -> R + Sync,
) -> Vec<R> {
    let n = items.len();
    let threads = threads.clamp(1, n.max(1));
    if threads == 1 {
        return items.into_iter().map(f).collect();
    }
    let slots: Vec<Mutex<Option<T>>> = items.into_iter().map(|t| Mutex::new(Some(t))).collect();
    let results: Vec<Mutex<Option<R>>> = (0..n).map(|_| Mutex::new(None)).collect();
    let next = AtomicUsize::new(0);
    std::thread::scope(|scope| {
        for _ in 0..threads {
            scope.spawn(|| {
                loop {
                    let i = next.fetch_add(1, Ordering::Relaxed);
                    if i >= n {
                        break;
                    }
                    let item = slots[i].lock().unwrap().take().expect("each item once");
                    let r = f(item);
                    *results[i].lock().unwrap() = Some(r);
                }
            });
        }
    });
    results
        .into_iter()
        .map(|r| r.into_inner().unwrap().expect("every item mapped"))
        .collect()
}

#[cfg(test)]
mod tests {
    #[test]
    fn order_is_kept_for_any_thread_count() {
        let want: Vec<u64> = (0..37u64).map(|x| x * x).collect();
        for threads in [1, 2, 3, 8, 64] {
            let got = super::par_map(threads, (0..37u64).collect(), |x| x * x);
            assert_eq!(got, want, "{threads} threads");
        }
        assert!(super::par_map(4, Vec::<u8>::new(), |x| x).is_empty());
    }
}
