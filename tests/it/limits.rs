//! The memory estimate against the heap a run really uses (the binary's counting allocator,
//! [`pamip::alloc`]), for every method, and the limits end to end through the library. One
//! test, run alone in a child process of the test binary: the peak must not be polluted by
//! other tests running at the same time.

use pamip::alloc;
use pamip::limits::Limits;
use pamip::pipeline::{self, InputOptions, Job, OutputOptions};
use pamip::Method;

fn job(dir: &std::path::Path, methods: Vec<Method>) -> Job {
    Job {
        input: InputOptions {
            mesh: dir.join("demo.obj"),
            ..Default::default()
        },
        methods,
        output: OutputOptions {
            out: dir.join("out"),
            ..Default::default()
        },
        ..Job::default()
    }
}

/// Runs the test `name` of this binary alone in a child process (the heap it counts is its
/// own); true in that child, where the test does its work.
fn alone(name: &str) -> bool {
    const CHILD: &str = "PAMIP_TEST_ALONE";
    if std::env::var_os(CHILD).is_some() {
        return true;
    }
    let out = std::process::Command::new(std::env::current_exe().unwrap())
        .args([name, "--exact", "--test-threads=1", "--nocapture"])
        .env(CHILD, "1")
        .output()
        .unwrap();
    let text =
        String::from_utf8_lossy(&out.stdout).into_owned() + &String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{name} failed alone:\n{text}");
    assert!(
        text.contains("1 passed"),
        "{name} did not run alone:\n{text}"
    );
    false
}

#[test]
fn memory_estimate_bounds_the_peak_and_the_budget_is_enforced() {
    if !alone("limits::memory_estimate_bounds_the_peak_and_the_budget_is_enforced") {
        return;
    }
    let tmp = tempfile::tempdir().unwrap();
    let mut report = Vec::new();
    let mut bad = Vec::new();
    let each = || Method::ALL.iter().map(|&m| vec![m]).collect::<Vec<_>>();
    // (mesh's example size, texture override: w x h RGBA, methods)
    for (size, texture, methods) in [
        (96, None, each()),
        (256, None, each()),
        (256, None, vec![Method::ALL.to_vec()]),
        (64, Some((300, 170)), each()),
        (
            512,
            None,
            vec![
                vec![Method::PamTent],
                vec![Method::PamBilinear],
                vec![Method::PamTrilinear],
            ],
        ),
    ] {
        let dir = tmp
            .path()
            .join(format!("s{size}-{}-{texture:?}", methods.len()));
        let ex = pamip::demo::example(size);
        pamip::demo::write_example(&ex, &dir).unwrap();
        drop(ex);
        let texture = texture.map(|(w, h)| {
            let img = image::RgbaImage::from_fn(w, h, |x, y| {
                image::Rgba([(x * 7) as u8, (y * 3) as u8, (x ^ y) as u8, 200])
            });
            let p = dir.join("t.png");
            img.save(&p).unwrap();
            p
        });
        for ms in methods {
            let mut j = job(&dir, ms.clone());
            j.input.texture = texture.clone();
            let base = alloc::reset();
            let r = pipeline::run(&j, &mut |_| {}).unwrap();
            let peak = (alloc::peak() - base) as u64;
            let est = r.memory.estimate.heap;
            let names: Vec<&str> = ms.iter().map(|m| m.name()).collect();
            report.push(format!(
                "{size}: {:<40} peak {:>10} estimate {:>10} ratio {:.2}",
                names.join(","),
                peak,
                est,
                est as f64 / peak as f64
            ));
            // An upper bound, but not a wild one.
            if est < peak || est > 4 * peak {
                bad.push(format!("{size} {names:?}: estimate {est}, peak {peak}"));
            }
            let _ = std::fs::remove_dir_all(&j.output.out);
        }
    }
    println!("{}", report.join("\n"));
    assert!(
        bad.is_empty(),
        "estimate below the peak or above 4x: {bad:#?}"
    );

    // The budget: one byte below the estimate refuses the run before the texture is decoded,
    // and writes nothing.
    let dir = tmp.path().join("s256-1-None");
    let mut j = job(&dir, vec![Method::PamTent]);
    let need = pipeline::run(&j, &mut |_| {})
        .unwrap()
        .memory
        .estimate
        .bytes;
    std::fs::remove_dir_all(&j.output.out).unwrap();
    j.limits = Limits {
        max_memory: Some(need - 1),
    };
    let err = pipeline::run(&j, &mut |_| {}).unwrap_err();
    let msg = err.to_string();
    assert!(matches!(err, pamip::Error::Limit(_)), "{msg}");
    assert!(
        msg.contains(&pamip::limits::format_bytes(need)),
        "says how much: {msg}"
    );
    assert!(msg.contains("--max-memory"), "{msg}");
    assert!(!j.output.out.exists());
    j.limits = Limits {
        max_memory: Some(need),
    };
    assert!(pipeline::run(&j, &mut |_| {}).is_ok());
}
