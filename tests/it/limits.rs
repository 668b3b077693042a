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

    eval_estimate_bounds_the_peak(tmp.path());
}

/// The same for evaluations (`pamip::eval::check_memory`: chains, stored copies, renders):
/// the orbit of the demo mesh and the plane, with and without image strips, at several render
/// sizes and sample counts; a budget one byte below the estimate is refused.
fn eval_estimate_bounds_the_peak(dir: &std::path::Path) {
    use pamip::eval::load::{SceneKind, SceneOptions};
    use pamip::eval::{self, Options};
    use pamip::write::OutputPlan;
    let ex = pamip::demo::example(128);
    let demo = dir.join("eval-demo");
    pamip::demo::write_example(&ex, &demo).unwrap();
    drop(ex);
    let mut report = Vec::new();
    let mut bad = Vec::new();
    let methods = vec![Method::Box, Method::PamBox, Method::PamBilinear];
    for (kind, size, samples, images, views) in [
        (SceneKind::Orbit, 64, 4, 0, 2),
        (SceneKind::Orbit, 192, 8, 1, 2),
        (SceneKind::Orbit, 256, 16, 2, 1),
        (SceneKind::Plane, 128, 4, 0, 4),
        (SceneKind::Plane, 256, 8, 4, 4),
    ] {
        let scene_opts = SceneOptions {
            kind,
            mesh: Some(demo.join("demo.obj")),
            plane_texture_size: 128,
            views,
            ..SceneOptions::default()
        };
        let opts = Options {
            methods: methods.clone(),
            distances: 3,
            size,
            samples,
            image_views: images,
            ..Options::default()
        };
        let out = dir.join(format!("eval-{kind:?}-{size}-{images}"));
        let base = alloc::reset();
        let plan = OutputPlan::new();
        let scene = scene_opts.load(views, &methods, &plan).unwrap();
        eval::plan_outputs(&scene, &opts, &out, &plan).unwrap();
        let est = eval::check_memory(&scene, &opts, &Limits::default(), 0)
            .unwrap()
            .heap;
        let need = est + est / 8 + pamip::limits::PROCESS_BYTES;
        let refused = eval::check_memory(
            &scene,
            &opts,
            &Limits {
                max_memory: Some(need - 1),
            },
            0,
        );
        assert!(
            matches!(refused, Err(pamip::Error::Limit(_))),
            "{refused:?}"
        );
        eval::evaluate(&scene, &opts, &out, &plan, &mut |_| {}).unwrap();
        drop(plan);
        drop(scene);
        let peak = (alloc::peak() - base) as u64;
        let what = format!("eval {kind:?} {size} px, S {samples}, {images} image views");
        report.push(format!(
            "{what:<40} peak {peak:>10} estimate {est:>10} ratio {:.2}",
            est as f64 / peak as f64
        ));
        if est < peak || est > 4 * peak {
            bad.push(format!("{what}: estimate {est}, peak {peak}"));
        }
    }
    println!("{}", report.join("\n"));
    assert!(
        bad.is_empty(),
        "estimate below the peak or above 4x: {bad:#?}"
    );
}
