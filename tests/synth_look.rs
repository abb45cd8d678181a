// TEMPORARY: dumps overlays for eyeballing; deleted before hand-over.
#[test]
#[ignore]
fn look() {
    let dir = std::path::PathBuf::from(std::env::var("LOOK_DIR").unwrap());
    let n: usize = std::env::var("LOOK_N").map(|v| v.parse().unwrap()).unwrap_or(6);
    let seed: u64 = std::env::var("LOOK_SEED").map(|v| v.parse().unwrap()).unwrap_or(1);
    let cfg = regseg::synth::SynthConfig { scenes: n, seed, overlays: true, ..Default::default() };
    let t = std::time::Instant::now();
    let s = regseg::synth::generate(&cfg, &dir).unwrap();
    eprintln!("{s:?} {:?}", t.elapsed());
}
#[test]
#[ignore]
fn standard() {
    let dir = std::path::PathBuf::from(std::env::var("LOOK_DIR").unwrap());
    let t = std::time::Instant::now();
    for (s, sum) in regseg::synth::generate_standard(&dir).unwrap() {
        eprintln!("{} {:?} {:?}", s.dir, sum, t.elapsed());
    }
}
