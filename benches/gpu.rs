//! `cargo bench --bench gpu`: particle-steps per second on the GPU adapter (lavapipe in CI)
//! beside the CPU backend, for the settled and the shaken Mixture A bed at N = 1k, 10k, 100k
//! and 1M — the same figures as `vibrobed bench --backend gpu`.

fn main() {
    let sizes: Vec<u32> = std::env::args()
        .skip(1)
        .filter_map(|a| a.parse().ok())
        .collect();
    let sizes = if sizes.is_empty() {
        vec![1000, 10_000, 100_000, 1_000_000]
    } else {
        sizes
    };
    match vibrobed::host::gpu::open(None) {
        Ok(ctx) => println!("gpu: {}", vibrobed::gpu::describe(&ctx.info)),
        Err(e) => {
            println!("no GPU adapter ({e}); CPU figures only");
        }
    }
    println!("cpu: {} rayon threads", rayon::current_num_threads());
    for n in sizes {
        for shaken in [false, true] {
            use vibrobed::gpu::fused::GpuStep;
            let steps = [GpuStep::Fused, GpuStep::Passes];
            for r in vibrobed::app::bench::bench_gpu(None, n, shaken, 2e7, &steps, None)
                .iter()
                .flatten()
            {
                println!("{}", vibrobed::app::bench::format_result(r));
            }
            println!(
                "{}",
                vibrobed::app::bench::format_result(&vibrobed::app::bench::bench_cpu(
                    n, shaken, 2e7
                ))
            );
        }
    }
}
