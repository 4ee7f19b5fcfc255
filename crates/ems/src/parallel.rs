//! Independent work split over threads: contiguous chunks in order, one result per chunk.
//!
//! The strategies' DP stages are too small for the engine's parallel path (three state nodes),
//! so what pays is whole independent pieces: the stages of a cycle's tables and the weights of
//! a sweep. Chunks are contiguous and results come back in input order, so a result does not
//! depend on the thread count.

use std::ops::Range;

/// `f` over `0..len` split into at most `threads` contiguous ranges of at least `min_chunk`
/// items each (one range, on the calling thread, when that leaves a single range), results in
/// range order. A worker that panics is re-raised on the caller (none does: library code does
/// not panic).
pub(crate) fn chunked<R, F>(len: usize, threads: usize, min_chunk: usize, f: F) -> Vec<R>
where
    R: Send,
    F: Fn(Range<usize>) -> R + Sync,
{
    let chunks = threads.min(len / min_chunk.max(1)).max(1);
    if chunks == 1 {
        return vec![f(0..len)];
    }
    let size = len.div_ceil(chunks);
    let ranges: Vec<Range<usize>> = (0..len)
        .step_by(size)
        .map(|start| start..(start + size).min(len))
        .collect();
    let f = &f;
    std::thread::scope(|scope| {
        let handles: Vec<_> = ranges[1..]
            .iter()
            .map(|r| {
                let r = r.clone();
                scope.spawn(move || f(r))
            })
            .collect();
        // The caller takes the first range itself.
        let mut out = Vec::with_capacity(ranges.len());
        out.push(f(ranges[0].clone()));
        for h in handles {
            match h.join() {
                Ok(r) => out.push(r),
                Err(payload) => std::panic::resume_unwind(payload),
            }
        }
        out
    })
}

#[cfg(test)]
mod tests {
    use super::chunked;

    #[test]
    fn chunks_cover_the_range_in_order_for_any_thread_count() {
        for len in [0, 1, 7, 100, 1001] {
            for threads in 1..6 {
                for min_chunk in [1, 10, 1000] {
                    let ranges = chunked(len, threads, min_chunk, |r| r);
                    let flat: Vec<usize> = ranges.iter().flat_map(|r| r.clone()).collect();
                    assert_eq!(flat, (0..len).collect::<Vec<_>>());
                    assert!(ranges.len() <= threads);
                    // Below two minimum chunks, one range on the calling thread.
                    if len < 2 * min_chunk {
                        assert_eq!(ranges.len(), 1);
                    }
                }
            }
        }
    }
}
