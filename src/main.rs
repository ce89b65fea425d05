fn main() -> std::process::ExitCode {
    // A build for x86-64-v3 (see .cargo/config.toml) on a CPU without AVX2 would die of an illegal
    // instruction somewhere later: say so instead, before any of that code runs.
    #[cfg(all(target_arch = "x86_64", target_feature = "avx2"))]
    if !(std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma"))
    {
        eprintln!(
            "error: this sph2d was built for x86-64-v3 (AVX2), which this CPU lacks; rebuild with \
             RUSTFLAGS=\"-C target-cpu=x86-64\" cargo build --release"
        );
        return std::process::ExitCode::from(2);
    }
    sph2d::cli::main()
}
