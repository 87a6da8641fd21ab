//! `cargo bench --bench ensemble [-- REPLICAS STEPS GPU_STEPS]`: REPLICAS (default 64)
//! Mixture A beds of 1000 particles (air on, 30 Hz, Γ 3.5, seeds 1…), each shaken from its
//! fill, as one ensemble against the same beds one after another: on the GPU when there is an
//! adapter (GPU_STEPS steps each, default 2000), then on the CPU backend (STEPS each, default
//! 20000). `vibrobed bench --ensemble REPLICAS` runs the same. See `vibrobed::app::bench::ensemble`.

fn main() {
    let args: Vec<u64> = std::env::args()
        .skip(1)
        .filter_map(|a| a.parse().ok())
        .collect();
    let replicas = *args.first().unwrap_or(&64) as u32;
    let steps = *args.get(1).unwrap_or(&20000);
    let gpu_steps = *args.get(2).unwrap_or(&2000);
    let ctx = match vibrobed::host::gpu::open(None) {
        Ok(c) => Some(c),
        Err(e) => {
            println!("no GPU ensemble: {e}");
            None
        }
    };
    use vibrobed::gpu::fused::GpuStep;
    vibrobed::app::bench::ensemble(
        ctx.as_ref(),
        replicas,
        steps,
        gpu_steps,
        &[GpuStep::Fused, GpuStep::Passes],
        None,
    );
}
