//! Threads of the batch calls: one vehicle (its core object and its output rows) per closure
//! call, in contiguous chunks.

/// Rows per thread below which one thread is used.
const CHUNK: usize = 128;

/// Threads a batch call may use: `IMUGUARD_THREADS` if set (1 turns the batch threading off,
/// e.g. in a pool of worker processes that already fills the cores), else the available
/// parallelism. Read once.
fn thread_count() -> usize {
    static THREADS: std::sync::OnceLock<usize> = std::sync::OnceLock::new();
    *THREADS.get_or_init(|| {
        std::env::var("IMUGUARD_THREADS")
            .ok()
            .and_then(|v| v.trim().parse::<usize>().ok())
            .filter(|&t| t >= 1)
            .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |t| t.get()))
    })
}

/// Run `f(i, &mut items[i], &mut rows[i])` for every item (a vehicle's core object) and its
/// rows (its slices of the output arrays), in contiguous chunks on the available cores when
/// the batch is large (each chunk owns its items and rows: no shared mutable state).
pub fn par_zip<T: Send, R: Send, F>(
    items: impl IntoIterator<Item = T>,
    rows: impl IntoIterator<Item = R>,
    f: F,
) where
    F: Fn(usize, &mut T, &mut R) + Sync,
{
    let mut both: Vec<(T, R)> = items.into_iter().zip(rows).collect();
    par_rows(&mut both, |i, (item, row)| f(i, item, row));
}

/// The pool of the batch calls: [`thread_count`] threads, started once and kept (spawning
/// threads per call, twice a simulated tick, cost more than the second core gave: on this
/// machine's two cores, `benches/sim_throughput.py` with `OPENBLAS_NUM_THREADS=1`, 1,000
/// vehicles, 608 vehicle-s per wall s with two threads spawned per call, 724 with one, 741
/// with this pool). None: one thread, or the pool could not be built (the calls then run
/// on the caller's thread).
fn pool() -> Option<&'static rayon::ThreadPool> {
    static POOL: std::sync::OnceLock<Option<rayon::ThreadPool>> = std::sync::OnceLock::new();
    POOL.get_or_init(|| {
        let threads = thread_count();
        (threads >= 2)
            .then(|| {
                rayon::ThreadPoolBuilder::new()
                    .num_threads(threads)
                    .build()
                    .ok()
            })
            .flatten()
    })
    .as_ref()
}

/// Run `f(i, &mut rows[i])` for every row, in contiguous chunks on the pool's threads when
/// the batch is large (each chunk owns its rows: no shared mutable state).
fn par_rows<B: Send, F>(rows: &mut [B], f: F)
where
    F: Fn(usize, &mut B) + Sync,
{
    use rayon::prelude::*;
    let n = rows.len();
    let pool = if n < 2 * CHUNK { None } else { pool() };
    let Some(pool) = pool else {
        for (i, r) in rows.iter_mut().enumerate() {
            f(i, r);
        }
        return;
    };
    let per = n.div_ceil(pool.current_num_threads());
    pool.install(|| {
        rows.par_chunks_mut(per).enumerate().for_each(|(c, chunk)| {
            for (k, r) in chunk.iter_mut().enumerate() {
                f(c * per + k, r);
            }
        });
    });
}

/// Rows per thread below which a row-wise helper (`attitude_from_thrust`) runs on one thread:
/// a pool dispatch costs some microseconds, a row some tens of nanoseconds.
const HELPER_ROWS: usize = 16_384;

/// `f(first row, outputs of those rows)` over `rows` in contiguous blocks: on the pool's
/// threads when there are enough rows, else on the caller's. `outs` holds one output slice
/// per row-wise output array, `width` values per row each; each block gets its rows of
/// every output.
pub fn par_row_blocks<T: Send, F>(outs: &mut [&mut [T]], widths: &[usize], rows: usize, f: F)
where
    F: Fn(usize, &mut [&mut [T]]) + Sync,
{
    use rayon::prelude::*;
    let pool = if rows < 2 * HELPER_ROWS { None } else { pool() };
    let Some(pool) = pool else {
        f(0, outs);
        return;
    };
    let per = rows.div_ceil(pool.current_num_threads());
    // Split every output into blocks of `per` rows.
    let mut blocks: Vec<Vec<&mut [T]>> = (0..rows.div_ceil(per)).map(|_| Vec::new()).collect();
    for (o, &w) in outs.iter_mut().zip(widths) {
        for (b, c) in blocks.iter_mut().zip(o.chunks_mut(per * w)) {
            b.push(c);
        }
    }
    pool.install(|| {
        blocks
            .par_iter_mut()
            .enumerate()
            .for_each(|(c, b)| f(c * per, b));
    });
}
