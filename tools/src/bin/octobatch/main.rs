//! `octobatch`: OctoMap's `graph2tree` done fast, the benchmark, map and scan statistics, map
//! comparison, the corridor benchmark set, and pictures of maps and ray distributions.
//!
//! Every subcommand explains its options with `--help`. Errors are one line on stderr,
//! `octobatch: <message>`, with a non-zero exit code. The subcommands live in
//! `tools/src/bin/octobatch/`, one module each.

mod args;
mod bench;
mod compare;
mod corridor;
mod debian;
mod distribution;
mod fail;
mod graph2tree;
mod info;
mod legacy;
mod maps;
mod output;
mod plot;
mod progress;
mod render;
mod scans;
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
