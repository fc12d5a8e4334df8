//! Procedural house generation throughput: houses per second on one core for the default
//! [`HouseSpec`], over seeds `0..N`. The peer measured in the same run is serialising each house
//! to scene JSON, so the printed ratio says how generation compares with merely writing a house.

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use gvln_scenes::{HouseGenerator, HouseSpec};
use std::hint::black_box;

const N: u64 = 64;

fn scenegen(c: &mut Criterion) {
    let gen = HouseGenerator::new(HouseSpec::default()).expect("default spec is valid");
    let houses: Vec<_> = (0..N).map(|s| gen.generate(s).expect("house")).collect();
    let objects: usize = houses.iter().map(|h| h.objects.len()).sum();
    println!(
        "scenegen: {N} houses, {:.1} objects per house",
        objects as f64 / N as f64
    );
    let mut g = c.benchmark_group("scenegen");
    g.throughput(Throughput::Elements(N));
    g.bench_function("generate_default_spec", |b| {
        b.iter(|| {
            for s in 0..N {
                black_box(gen.generate(black_box(s)).expect("house"));
            }
        })
    });
    g.bench_function("peer_to_json", |b| {
        b.iter(|| {
            for h in &houses {
                black_box(h.to_json());
            }
        })
    });
    g.finish();
    // a plain wall-clock figure too, so the report does not depend on criterion's output format
    let t = std::time::Instant::now();
    let mut k = 0u64;
    while t.elapsed().as_secs_f64() < 2.0 {
        black_box(gen.generate(k % 1000).expect("house"));
        k += 1;
    }
    let gen_rate = k as f64 / t.elapsed().as_secs_f64();
    let t = std::time::Instant::now();
    let mut j = 0u64;
    while t.elapsed().as_secs_f64() < 1.0 {
        black_box(houses[(j % N) as usize].to_json());
        j += 1;
    }
    let json_rate = j as f64 / t.elapsed().as_secs_f64();
    println!(
        "scenegen: {gen_rate:.0} houses/s generated (one core), {json_rate:.0} houses/s serialised to JSON; ratio {:.2}",
        gen_rate / json_rate
    );
}

criterion_group!(benches, scenegen);
criterion_main!(benches);
