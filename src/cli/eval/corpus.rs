//! `pamip eval --corpus`: every scene of the frozen content corpus (`pamip::eval::corpus`),
//! one summary table over all of them.

use pamip::eval::corpus::{self, CorpusOptions, CorpusProgress, MethodLine};
use pamip::limits::Limits;
use pamip::write::OutputPlan;

use super::EvalArgs;
use crate::cli::progress;

pub(super) fn run(a: &EvalArgs) -> anyhow::Result<()> {
    let specs = if a.scenes.is_empty() {
        corpus::scenes()
    } else {
        corpus::select(&a.scenes)?
    };
    let assets = a
        .assets
        .clone()
        .unwrap_or_else(|| corpus::DEFAULT_ASSETS.into());
    let mut opts = CorpusOptions::frozen(assets);
    if !a.methods.is_empty() {
        opts.methods = a.methods.clone();
    }
    opts.solve.tolerance = a.scene.process.tolerance;
    opts.solve.fit_for = a.scene.process.fit_for.fit_for;
    opts.limits = Limits {
        max_memory: a.scene.max_memory,
    };
    // Every file read, then every file written, checked before anything is built.
    let plan = OutputPlan::new().with_hint("choose another --out");
    let loaded = corpus::load(&specs, &opts, &plan)?;
    if let Some(first) = loaded.skipped.first() {
        if !a.scenes.is_empty() {
            anyhow::bail!(
                "{}: not found (needed by scene {}); give the shared assets with --assets DIR",
                first.missing.display(),
                first.scene
            );
        }
        let mut missing: Vec<&std::path::Path> = Vec::new();
        for s in &loaded.skipped {
            if !missing.contains(&s.missing.as_path()) {
                missing.push(&s.missing);
            }
        }
        for m in missing {
            let scenes: Vec<&str> = loaded
                .skipped
                .iter()
                .filter(|s| s.missing == m)
                .map(|s| s.scene.as_str())
                .collect();
            eprintln!(
                "warning: {}: not found; skipping {} (give the shared assets with --assets DIR)",
                m.display(),
                scenes.join(", ")
            );
        }
    }
    corpus::plan_outputs(&loaded, &opts, &a.out, &plan)?;
    let template = "{spinner} {prefix} [{bar:30}] {pos}/{len} {msg} ({elapsed})";
    let bar = progress::bar(0, template);
    let mut progress = |p: CorpusProgress| {
        if let Some(b) = &bar {
            match p {
                CorpusProgress::Scene { index, total, name } => {
                    b.set_prefix(format!("{}/{total} {name}", index + 1));
                }
                CorpusProgress::Eval(p) => progress::eval_step(b, p),
            }
        }
    };
    let report = corpus::evaluate_into(&loaded, &opts, &a.out, &plan, &mut progress)?;
    // Every file is staged: renamed into place together (a failure before leaves nothing).
    plan.commit()?;
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    let total = report
        .timings
        .get("total")
        .and_then(|v| v.as_f64())
        .unwrap_or(0.0);
    if a.json {
        let v = serde_json::json!({
            "summary": report.summary,
            "skipped": report.skipped,
            "timings": report.timings,
            "report": a.out.join("corpus.json"),
            "markdown": a.out.join("corpus.md"),
            "index": a.out.join("index.html"),
        });
        println!("{}", serde_json::to_string_pretty(&v)?);
        return Ok(());
    }
    println!(
        "corpus: {} scenes ({} skipped), {}x{} px, S = {}, {} distances",
        loaded.scenes.len(),
        report.skipped.len(),
        opts.size,
        opts.size,
        opts.samples,
        opts.distances
    );
    for (title, lines) in [
        ("tuning rows", &report.summary.corpus_tuning),
        ("held-out rows", &report.summary.corpus_held_out),
    ] {
        println!("  {title}:");
        print_lines(lines);
    }
    println!(
        "total {total:.1} s; tables in {}, every number in {}",
        a.out.join("corpus.md").display(),
        a.out.join("corpus.json").display()
    );
    Ok(())
}

fn print_lines(lines: &[MethodLine]) {
    let f = |x: Option<f64>| x.map_or_else(|| "-".into(), |v| format!("{v:.3}"));
    println!(
        "    {:<26} {:>9} {:>9} {:>11} {:>7} {:>9} {:>10} {:>7} {:>7} {:>6}",
        "method",
        "mean RMSE",
        "mean/box",
        "pooled/box",
        "FLIP",
        "worst/box",
        ">1.02 box",
        ">box",
        "counted",
        "best"
    );
    for l in lines {
        println!(
            "    {:<26} {:>9.5} {:>9} {:>11} {:>7.4} {:>9} {:>10} {:>7} {:>7} {:>6}",
            l.method,
            l.mean_rmse,
            f(l.mean_vs_box),
            f(l.pooled_vs_box),
            l.mean_flip,
            f(l.worst_ratio),
            l.above_target,
            l.above_box,
            l.counted,
            l.best_scenes.unwrap_or(0)
        );
    }
}
