//! `cargo bench`: particle-steps per second of the CPU backend for the settled and the
//! shaken Mixture A bed (no gas) at N = 1k, 10k, 100k — the same figures as
//! `vibrobed bench --backend cpu`.

fn main() {
    // `cargo bench` passes --bench; a filter argument picks sizes, e.g. `cargo bench -- 1000`
    let sizes: Vec<u32> = std::env::args()
        .skip(1)
        .filter_map(|a| a.parse().ok())
        .collect();
    let sizes = if sizes.is_empty() {
        vec![1000, 10_000, 100_000]
    } else {
        sizes
    };
    println!(
        "CPU backend, {} rayon threads",
        rayon::current_num_threads()
    );
    for n in sizes {
        for shaken in [false, true] {
            println!(
                "{}",
                vibrobed::app::bench::format_result(&vibrobed::app::bench::bench_cpu(
                    n, shaken, 2e7
                ))
            );
        }
    }
}
