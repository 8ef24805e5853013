//! `octobatch`: OctoMap's `graph2tree` done fast, the benchmark, map and scan statistics, map
//! comparison, the corridor benchmark set, and pictures of maps and ray distributions.
//!
//! Every subcommand explains its options with `--help`. Errors are one line on stderr,
//! `octobatch: <message>`, with a non-zero exit code. The subcommands live in
//! `src/bin/octobatch/`, one module each.

#[path = "octobatch/args.rs"]
mod args;
#[path = "octobatch/bench.rs"]
mod bench;
#[path = "octobatch/compare.rs"]
mod compare;
#[path = "octobatch/corridor.rs"]
mod corridor;
#[path = "octobatch/debian.rs"]
mod debian;
#[path = "octobatch/distribution.rs"]
mod distribution;
#[path = "octobatch/fail.rs"]
mod fail;
#[path = "octobatch/graph2tree.rs"]
mod graph2tree;
#[path = "octobatch/info.rs"]
mod info;
#[path = "octobatch/legacy.rs"]
mod legacy;
#[path = "octobatch/maps.rs"]
mod maps;
#[path = "octobatch/output.rs"]
mod output;
#[path = "octobatch/plot.rs"]
mod plot;
#[path = "octobatch/progress.rs"]
mod progress;
#[path = "octobatch/render.rs"]
mod render;
#[path = "octobatch/scans.rs"]
mod scans;
#[path = "octobatch/treestats.rs"]
mod treestats;

use std::process::ExitCode;

use clap::Parser;

use args::{Cli, Command};
use fail::Fail;

fn run(cli: &Cli) -> Result<ExitCode, Fail> {
    let out = output::Output::new(cli.quiet, cli.json);
    match &cli.command {
        Command::Graph2tree(a) => graph2tree::run(a, &out),
        Command::Info(a) => info::run(a, &out),
        Command::Compare(a) => compare::run(a, &out),
        Command::Corridor(a) => corridor::run(a, &out),
        Command::Render(a) => render::run(a, &out),
        Command::Distribution(a) => distribution::run(a, &out),
        Command::Bench(a) => bench::run(a, &out),
    }
}

fn main() -> ExitCode {
    fail::install_panic_hook();
    let cli = match Cli::try_parse_from(legacy::translate(std::env::args_os())) {
        Ok(cli) => cli,
        Err(e) => return fail::clap_error(&e),
    };
    match run(&cli) {
        Ok(code) => code,
        Err(f) => f.report(),
    }
}
