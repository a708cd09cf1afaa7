//! Inference speed on the paper's 7x7 system: `cargo bench -p rotorlab-fuzzy`.
//! Inputs cycle through 1024 fixed pseudo-random points in [-0.7, 0.7]^2 (some clamped).

use divan::{black_box, Bencher};
use rotorlab_fuzzy::{paper, CompiledGrid2, Engine};

fn main() {
    divan::main();
}

fn inputs() -> Vec<[f64; 2]> {
    let mut s: u64 = 0x9E3779B97F4A7C15;
    (0..1024)
        .map(|_| {
            let mut r = || {
                s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
                (s >> 11) as f64 / (1u64 << 53) as f64 * 1.4 - 0.7
            };
            [r(), r()]
        })
        .collect()
}

#[divan::bench]
fn compiled_grid(b: Bencher) {
    let c = CompiledGrid2::compile(&paper::paper_system()).unwrap();
    let xs = inputs();
    let mut k = 0;
    b.bench_local(|| {
        k = (k + 1) & 1023;
        let x = xs[k];
        black_box(c.eval(black_box(x[0]), black_box(x[1])))
    });
}

#[divan::bench]
fn general_sugeno(b: Bencher) {
    let mut e = Engine::new(paper::paper_system()).unwrap();
    let xs = inputs();
    let mut out = [0.0];
    let mut k = 0;
    b.bench_local(|| {
        k = (k + 1) & 1023;
        e.evaluate(black_box(&xs[k]), &mut out).unwrap();
        black_box(out[0])
    });
}

#[divan::bench(args = [101, 1001])]
fn general_mamdani_centroid(b: Bencher, points: usize) {
    let mut e = Engine::new(paper::paper_system_mamdani(points)).unwrap();
    let xs = inputs();
    let mut out = [0.0];
    let mut k = 0;
    b.bench_local(|| {
        k = (k + 1) & 1023;
        e.evaluate(black_box(&xs[k]), &mut out).unwrap();
        black_box(out[0])
    });
}
