//! The command line: subcommands and their options (clap derive).

use std::path::PathBuf;

use clap::{Args, Parser, Subcommand, ValueEnum};
use octobatch_tools::text::TextLimits;

/// Fast, OctoMap-exact occupancy maps from recorded scans.
#[derive(Debug, Parser)]
#[command(name = "octobatch", version, propagate_version = true)]
pub struct Cli {
    /// Print nothing but errors: no progress bars, no summary.
    #[arg(long, global = true)]
    pub quiet: bool,
    /// Print a machine-readable JSON summary on stdout instead of the text summary.
    #[arg(long, global = true)]
    pub json: bool,
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Build a map from a scan graph, as OctoMap's graph2tree (same flags, same files).
    #[command(
        allow_negative_numbers = true,
        after_help = "graph2tree's single-dash spellings work too: -res 0.05, -compressML, \
                      -clamping 0.12 0.97, -sensor 0.4 0.7, -simple, -discretize, -log.\n\
                      Writes OUTPUT (the maximum-likelihood .bt), OUTPUT.ot (the pruned tree \
                      with log-odds) and OUTPUT_ml.ot (maximum likelihood), byte for byte as \
                      Debian's graph2tree writes them."
    )]
    Graph2tree(Graph2treeArgs),
    /// Show what a map (.bt, .ot), scan graph (.graph) or point cloud (.pcd, text) holds.
    Info(InfoArgs),
    /// Compare two maps (.bt or .ot), as compare_octrees: exit code 0 only when they are equal.
    Compare(CompareArgs),
    /// Generate the corridor benchmark set (66 scans simulated in geb079.bt) as a .graph.
    Corridor(CorridorArgs),
    /// Draw a map top-down (or a horizontal slice) as a PNG.
    Render(RenderArgs),
    /// Draw the k-d ray distribution of one scan over threads (the paper's Fig. 2) as a PNG.
    Distribution(DistributionArgs),
    /// Run the C++ benchmark (octobatch_bench, OctoMap against every method) and plot it.
    Bench(BenchArgs),
}

/// A batching method (see `octobatch::Method`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum MethodArg {
    /// One thread, OctoMap's computeUpdate.
    #[value(name = "serial")]
    Serial,
    /// OctoMap's OpenMP scheme: parallel rays, one locked set.
    #[value(name = "shared")]
    Shared,
    /// The paper's k-d distribution, midpoint splits.
    #[value(name = "kd_midpoint")]
    KdMidpoint,
    /// The paper's k-d distribution, workload-balanced splits.
    #[value(name = "kd_balanced")]
    KdBalanced,
    /// The fastest exact method.
    #[value(name = "auto")]
    Auto,
}

impl From<MethodArg> for octobatch::Method {
    fn from(m: MethodArg) -> Self {
        match m {
            MethodArg::Serial => Self::Serial,
            MethodArg::Shared => Self::Shared,
            MethodArg::KdMidpoint => Self::KdMidpoint,
            MethodArg::KdBalanced => Self::KdBalanced,
            MethodArg::Auto => Self::Auto,
        }
    }
}

/// `octobatch graph2tree`: graph2tree's flags, with its meanings and defaults.
#[derive(Debug, Args)]
pub struct Graph2treeArgs {
    /// The scans: a scan graph (.graph), or one point cloud (.pcd, x y z text, .bz2).
    #[arg(short, long, value_name = "FILE")]
    pub input: PathBuf,
    #[command(flatten)]
    pub limits: TextLimitArgs,
    /// The map to write (.bt); OUTPUT.ot and OUTPUT_ml.ot are written beside it.
    #[arg(short, long, value_name = "FILE")]
    pub output: PathBuf,
    /// Cell size in metres.
    #[arg(long, default_value_t = 0.1, value_name = "METRES")]
    pub res: f64,
    /// Maximum range in metres: longer rays are cut there and mark no cell occupied (negative: none).
    #[arg(short, long, default_value_t = -1.0, value_name = "METRES")]
    pub maxrange: f64,
    /// Insert only the first N scans (N <= 0: all).
    #[arg(short = 'n', long = "scans", default_value_t = -1, value_name = "N")]
    pub max_scans: i64,
    /// Write OUTPUT.log: the tree's memory after every scan.
    #[arg(long)]
    pub log: bool,
    /// The points are already in global coordinates: do not transform them by the node poses.
    #[arg(short = 'g', long = "global")]
    pub global: bool,
    /// No effect (graph2tree prunes during every insertion); accepted for compatibility.
    #[arg(long)]
    pub compress: bool,
    /// Convert to maximum likelihood and prune after every scan (lossy).
    #[arg(long = "compressML", alias = "compress-ml")]
    pub compress_ml: bool,
    /// Insert ray by ray (OctoMap's insertPointCloudRays; serial, ignores --maxrange).
    #[arg(long)]
    pub simple: bool,
    /// Cast rays to the centres of the end cells, one ray per cell (faster, approximate).
    #[arg(long)]
    pub discretize: bool,
    /// Clamping probabilities, 0 <= MIN < MAX <= 1 (default: OctoMap's 0.1192 0.971).
    #[arg(long, num_args = 2, value_names = ["MIN", "MAX"])]
    pub clamping: Option<Vec<f64>>,
    /// Sensor model: probabilities of a miss and a hit, 0 <= MISS < HIT <= 1 (default 0.4 0.7).
    #[arg(long, num_args = 2, value_names = ["MISS", "HIT"])]
    pub sensor: Option<Vec<f64>>,
    /// Threads for batching and applying the updates (0: all cores).
    #[arg(long, default_value_t = 0)]
    pub threads: usize,
    /// Batching method; every method builds the same map.
    #[arg(long, value_enum, default_value = "auto")]
    pub method: MethodArg,
    /// Also run Debian's graph2tree on the same input and flags: report its time, the
    /// speed-up, and whether the files are identical (exit code 3 if not).
    #[arg(long)]
    pub compare: bool,
    /// The graph2tree program for --compare.
    #[arg(long, default_value = "/usr/bin/graph2tree", value_name = "PATH")]
    pub graph2tree_bin: PathBuf,
}

/// `octobatch info FILE`.
#[derive(Debug, Args)]
pub struct InfoArgs {
    /// The file: .bt, .ot, .graph, or a point cloud (.pcd, x y z text, optionally .bz2).
    pub file: PathBuf,
    #[command(flatten)]
    pub limits: TextLimitArgs,
}

/// What a text point cloud (x y z lines, plain or .bz2) may hold before reading it stops with an
/// error, so that a small compressed file cannot fill memory.
#[derive(Clone, Copy, Debug, Args)]
pub struct TextLimitArgs {
    /// The most points a text point cloud may hold.
    #[arg(long, value_name = "N", default_value_t = TextLimits::default().max_points)]
    pub max_points: u64,
    /// The most bytes of text (after bzip2 decompression) a text point cloud may hold.
    #[arg(long, value_name = "BYTES", default_value_t = TextLimits::default().max_bytes)]
    pub max_text_bytes: u64,
}

impl TextLimitArgs {
    /// The limits for the reader.
    pub fn limits(&self) -> TextLimits {
        TextLimits {
            max_bytes: self.max_text_bytes,
            max_points: self.max_points,
        }
    }
}

/// `octobatch compare A B`.
#[derive(Debug, Args)]
pub struct CompareArgs {
    /// The first map (.bt or .ot).
    pub first: PathBuf,
    /// The second map (.bt or .ot).
    pub second: PathBuf,
}

/// Where Debian's liboctomap-dev puts OctoMap's example data.
pub const DATA_DIR: &str = "/usr/share/doc/liboctomap-dev/examples/data";

/// `octobatch corridor`.
#[derive(Debug, Args)]
pub struct CorridorArgs {
    /// The scan graph to write.
    #[arg(short, long, default_value = "corridor.graph")]
    pub output: PathBuf,
    /// The map the scans are simulated in (Debian's FR-079 corridor).
    #[arg(long, default_value_t = format!("{DATA_DIR}/geb079.bt"))]
    pub map: String,
    /// The real scan whose ray directions every simulated scan uses.
    #[arg(long, default_value_t = format!("{DATA_DIR}/scan.dat.bz2"))]
    pub pattern: String,
    /// Generate only the first N of the 66 scans.
    #[arg(long, default_value_t = 66, value_parser = clap::value_parser!(u32).range(1..=66))]
    pub scans: u32,
    /// Threads for casting the rays (0: all cores).
    #[arg(long, default_value_t = 0)]
    pub threads: usize,
}

/// `octobatch render MAP`.
#[derive(Debug, Args)]
pub struct RenderArgs {
    /// The map (.bt or .ot).
    pub map: PathBuf,
    /// The PNG to write.
    #[arg(short, long, default_value = "map.png")]
    pub output: PathBuf,
    /// Draw the horizontal cut at this height (metres) instead of the view from above.
    #[arg(long, value_name = "Z", allow_negative_numbers = true)]
    pub slice: Option<f64>,
    /// Leave out cells whose bottom lies above this height (metres), e.g. the ceiling.
    #[arg(long, value_name = "Z", allow_negative_numbers = true)]
    pub max_z: Option<f64>,
    /// Pixels along the longer side of the map.
    #[arg(long, default_value_t = 1200, value_parser = clap::value_parser!(u32).range(100..=8000))]
    pub size: u32,
}

/// `octobatch distribution SCAN`.
#[derive(Debug, Args)]
pub struct DistributionArgs {
    /// The scan: a point cloud (.pcd, x y z text, .bz2) or a scan graph (.graph, see --node).
    pub scan: PathBuf,
    #[command(flatten)]
    pub limits: TextLimitArgs,
    /// The PNG to write.
    #[arg(short, long, default_value = "rays.png")]
    pub output: PathBuf,
    /// Threads (boxes) to distribute the rays over.
    #[arg(long, default_value_t = 8, value_parser = clap::value_parser!(u32).range(1..=1024))]
    pub threads: u32,
    /// The k-d split: kd_balanced (workload-balanced) or kd_midpoint.
    #[arg(long, default_value = "kd_balanced", value_parser = ["kd_balanced", "kd_midpoint"])]
    pub method: String,
    /// Cell size in metres (the workload of a ray is counted in cells).
    #[arg(long, default_value_t = 0.1)]
    pub res: f64,
    /// Maximum range in metres (negative: none).
    #[arg(short, long, default_value_t = -1.0, allow_negative_numbers = true)]
    pub maxrange: f64,
    /// For a .graph file: the index of the scan to draw (0 is the first).
    #[arg(long, default_value_t = 0)]
    pub node: usize,
    /// Picture width in pixels.
    #[arg(long, default_value_t = 1200, value_parser = clap::value_parser!(u32).range(200..=8000))]
    pub width: u32,
    /// Picture height in pixels.
    #[arg(long, default_value_t = 700, value_parser = clap::value_parser!(u32).range(200..=8000))]
    pub height: u32,
}

/// `octobatch bench`.
#[derive(Debug, Args)]
pub struct BenchArgs {
    /// The benchmark program (built by CMake with liboctomap).
    #[arg(
        long,
        env = "OCTOBATCH_BENCH",
        default_value = "build/cpp_tests/bench/octobatch_bench"
    )]
    pub bench_bin: PathBuf,
    /// Where the benchmark writes its raw numbers (CSV).
    #[arg(long, default_value = "bench.csv")]
    pub csv: PathBuf,
    /// Draw FPS against threads per method from the CSV into this PNG.
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// Do not run the benchmark; plot (or print with --json) the existing --csv file.
    #[arg(long)]
    pub no_run: bool,
    /// What to plot: "insert" (overall insertPointCloud FPS) or "batch" (computeUpdate alone).
    #[arg(long, default_value = "insert", value_parser = ["insert", "batch"])]
    pub kind: String,
    /// Datasets, comma-separated (corridor, scan, spherical).
    #[arg(long)]
    pub datasets: Option<String>,
    /// Resolutions in metres, comma-separated.
    #[arg(long)]
    pub resolutions: Option<String>,
    /// Thread counts, comma-separated.
    #[arg(long)]
    pub threads: Option<String>,
    /// Methods, comma-separated (serial, shared, kd_midpoint, kd_balanced, auto).
    #[arg(long)]
    pub methods: Option<String>,
    /// Runs per measurement (the median is kept).
    #[arg(long)]
    pub repeats: Option<u32>,
    /// At most this many scans per dataset.
    #[arg(long)]
    pub scans: Option<u64>,
    /// The corridor set's .graph file (generated there when missing).
    #[arg(long)]
    pub graph: Option<PathBuf>,
    /// More arguments for the benchmark program, after `--`.
    #[arg(last = true)]
    pub extra: Vec<String>,
}
