//! Filling a slice on all cores, for start-up work without dependencies
//! between elements (terrain grid nodes, the mission sampler's dense curve
//! points). Each element is computed exactly as one thread would compute
//! it, so the result does not depend on how the work was split.

/// Below this many elements one thread does it all (a spawn costs more).
const MIN_PARALLEL: usize = 4096;

/// The cores this process may use, asked of the system once (each asking
/// reads the cgroup's CPU quota, a dozen system calls).
pub fn cores() -> usize {
    static CORES: std::sync::OnceLock<usize> = std::sync::OnceLock::new();
    *CORES.get_or_init(|| std::thread::available_parallelism().map_or(1, |n| n.get()))
}

/// `out[k] = f(k)` for every k, over up to four threads.
pub fn fill<T: Send>(out: &mut [T], f: impl Fn(usize) -> T + Sync) {
    fill_chunks(out, |offset, chunk| {
        for (k, v) in chunk.iter_mut().enumerate() {
            *v = f(offset + k);
        }
    });
}

/// `fill(offset, chunk)` over up to four contiguous chunks of `out`, one
/// per thread, `offset` being the index in `out` of the chunk's first
/// element.
pub fn fill_chunks<T: Send>(out: &mut [T], fill: impl Fn(usize, &mut [T]) + Sync) {
    let threads = cores().min(4);
    if threads == 1 || out.len() < MIN_PARALLEL {
        return fill(0, out);
    }
    let per = out.len().div_ceil(threads);
    let mut chunks = out.chunks_mut(per);
    let first = chunks.next();
    std::thread::scope(|s| {
        for (b, chunk) in chunks.enumerate() {
            let fill = &fill;
            s.spawn(move || fill((b + 1) * per, chunk));
        }
        if let Some(chunk) = first {
            fill(0, chunk);
        }
    });
}

#[cfg(test)]
mod tests {
    #[test]
    fn every_element_once_in_place() {
        for n in [0, 1, 4095, 4096, 10_001] {
            let mut v = vec![usize::MAX; n];
            super::fill(&mut v, |k| k * 3);
            assert!(v.iter().enumerate().all(|(k, &x)| x == k * 3), "n = {n}");
        }
    }
}
