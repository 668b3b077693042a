//! `pamip batch`: many glTF assets, one progress bar, a summary table, a non-zero exit status
//! when any asset failed (the others still finish).

use std::path::PathBuf;

use clap::Args;
use pamip::batch::{self, BatchOptions, Outcome, Status};

use super::gltf::GltfSettings;
use super::progress;

#[derive(Args, Debug)]
pub struct BatchArgs {
    /// A manifest (.json: assets, outputs and options; see `pamip::batch`) or a directory
    /// whose .gltf and .glb files (recursively) are the assets.
    pub source: PathBuf,
    /// Directory mode: where the outputs go, at the assets' paths under the directory.
    #[arg(long, short = 'o', value_name = "DIR", default_value = "pamip-out")]
    pub out: PathBuf,
    /// Assets processed at once (default: the number of cores); fewer run together when their
    /// estimated memory would exceed the memory budget (--max-memory, default half of the
    /// memory available).
    #[arg(long, short = 'j', value_name = "N")]
    pub jobs: Option<usize>,
    /// Memory budget, such as 4GiB, 512MiB or 8GB: each texture's run is checked against it
    /// before its texture is decoded, as in `pamip generate` (an asset that would need more
    /// fails alone), and the assets running at once share it. Default: the machine's physical
    /// memory for one texture, half of the memory available for the assets at once.
    #[arg(long, value_name = "SIZE", value_parser = super::parse_size)]
    pub max_memory: Option<u64>,
    /// Process only the I-th of N disjoint parts of the list (1 <= I <= N), e.g. one per
    /// machine of a CI matrix or a Slurm array.
    #[arg(long, value_name = "I/N", value_parser = batch::parse_shard)]
    pub shard: Option<(usize, usize)>,
    /// Process even the assets whose outputs are up to date.
    #[arg(long)]
    pub force: bool,
    /// Print the outcomes as one JSON object on stdout instead of the table.
    #[arg(long)]
    pub json: bool,
    /// Options for every asset (a manifest's own options win over these).
    #[command(flatten)]
    pub settings: GltfSettings,
}

pub fn run(a: BatchArgs) -> anyhow::Result<()> {
    let defaults = a.settings.options()?;
    let jobs = if a.source.is_dir() {
        batch::plan_dir(&a.source, &a.out, &defaults)?
    } else {
        batch::plan_manifest_with(&a.source, &defaults)?
    };
    let total = jobs.len();
    let jobs = match a.shard {
        Some((i, n)) => batch::shard(&jobs, i, n),
        None => jobs,
    };
    let mut opts = BatchOptions {
        force: a.force,
        ..BatchOptions::default()
    };
    if let Some(j) = a.jobs {
        opts.jobs = j.max(1);
    }
    if let Some(m) = a.max_memory {
        opts.memory_budget = m;
        opts.limits.max_memory = Some(m);
    }
    let bar = progress::bar(jobs.len() as u64, progress::TEMPLATE);
    let outcomes = batch::run(&jobs, &opts, &|o: &Outcome| {
        if let Some(b) = &bar {
            b.inc(1);
            b.set_message(o.name.clone());
        }
    });
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    let failed = outcomes
        .iter()
        .filter(|o| matches!(o.status, Status::Failed(_)))
        .count();
    if a.json {
        let v = serde_json::json!({
            "assets": total,
            "shard": a.shard.map(|(i, n)| format!("{i}/{n}")),
            "outcomes": outcomes,
        });
        println!("{}", serde_json::to_string_pretty(&v)?);
    } else {
        print_table(&outcomes, total, a.shard);
    }
    if let Some((o, e)) = outcomes.iter().find_map(|o| match &o.status {
        Status::Failed(e) => Some((o, e)),
        _ => None,
    }) {
        // One line: how many, and the first failure, naming its asset (the table has them all).
        let first = if e.contains(&o.name) {
            e.clone()
        } else {
            format!("{}: {e}", o.name)
        };
        anyhow::bail!("{failed} of {} assets failed; {first}", outcomes.len());
    }
    Ok(())
}

fn print_table(outcomes: &[Outcome], total: usize, shard: Option<(usize, usize)>) {
    let width = outcomes
        .iter()
        .map(|o| o.name.len())
        .max()
        .unwrap_or(5)
        .max(5);
    println!(
        "{:<10} {:<width$} {:>6} {:>12} {:>8}  output",
        "status", "asset", "chains", "bytes", "seconds"
    );
    for o in outcomes {
        let (status, note) = match &o.status {
            Status::Done if o.levels_dropped > 0 => (
                "done",
                format!(
                    "  {} top level{} dropped (--max-texel-density), {} bytes of GPU memory saved",
                    o.levels_dropped,
                    if o.levels_dropped == 1 { "" } else { "s" },
                    o.gpu_bytes_saved
                ),
            ),
            Status::Done => ("done", String::new()),
            Status::UpToDate => ("up-to-date", String::new()),
            Status::Failed(e) => ("FAILED", format!("  {e}")),
        };
        println!(
            "{:<10} {:<width$} {:>6} {:>12} {:>8.2}  {}{note}",
            status,
            o.name,
            o.chains,
            o.bytes,
            o.seconds,
            o.output.display()
        );
    }
    let count = |f: fn(&Status) -> bool| outcomes.iter().filter(|o| f(&o.status)).count();
    let shard = shard
        .map(|(i, n)| format!(" (shard {i}/{n} of {total})"))
        .unwrap_or_default();
    println!(
        "{} assets{shard}: {} done, {} up to date, {} failed",
        outcomes.len(),
        count(|s| *s == Status::Done),
        count(|s| *s == Status::UpToDate),
        count(|s| matches!(s, Status::Failed(_)))
    );
}
