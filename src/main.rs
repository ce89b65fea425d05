fn main() -> std::process::ExitCode {
    // A build for x86-64-v3 (see .cargo/config.toml) on a CPU without AVX2 would die of an illegal
    // instruction somewhere later: say so instead, before any of that code runs.
    // (`is_x86_feature_detected!` cannot tell: in such a build it is true at compile time.)
    #[cfg(all(target_arch = "x86_64", target_feature = "avx2"))]
    if !cpu_has_avx2() {
        eprintln!(
            "error: this sph2d was built for x86-64-v3 (AVX2), which this CPU lacks; rebuild with \
             RUSTFLAGS=\"-C target-cpu=x86-64\" cargo build --release"
        );
        return std::process::ExitCode::from(2);
    }
    sph2d::cli::main()
}

/// CPUID leaf 7, EBX bit 5: AVX2.
#[cfg(all(target_arch = "x86_64", target_feature = "avx2"))]
fn cpu_has_avx2() -> bool {
    let leaf7 = std::arch::x86_64::__cpuid_count(7, 0);
    leaf7.ebx & (1 << 5) != 0
}
