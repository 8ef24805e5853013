//! OctoMap's spellings: `graph2tree` takes multi-letter flags with one dash (`-res 0.05`,
//! `-compressML`); clap reads those as bundles of short flags, so they are rewritten to their
//! long forms (`--res`, `--compressML`) before parsing.

use std::ffi::OsString;

/// graph2tree's flags that have more than one letter after a single dash.
const GRAPH2TREE_FLAGS: [&str; 8] = [
    "-res",
    "-log",
    "-simple",
    "-discretize",
    "-compress",
    "-compressML",
    "-clamping",
    "-sensor",
];

/// The command line with graph2tree's single-dash flags, after the `graph2tree` subcommand,
/// given a second dash.
pub fn translate(args: impl IntoIterator<Item = OsString>) -> Vec<OsString> {
    let mut out = Vec::new();
    let mut in_graph2tree = false;
    let mut seen_subcommand = false;
    for (i, arg) in args.into_iter().enumerate() {
        let text = arg.to_str().unwrap_or_default();
        if i > 0 && !seen_subcommand && !text.starts_with('-') {
            seen_subcommand = true;
            in_graph2tree = text == "graph2tree";
        } else if in_graph2tree && GRAPH2TREE_FLAGS.contains(&text) {
            out.push(OsString::from(format!("-{text}")));
            continue;
        }
        out.push(arg);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn t(args: &[&str]) -> Vec<String> {
        translate(args.iter().map(OsString::from))
            .into_iter()
            .map(|a| a.into_string().unwrap())
            .collect()
    }

    #[test]
    fn rewrites_graph2tree_flags_only_after_its_subcommand() {
        assert_eq!(
            t(&[
                "ob",
                "--quiet",
                "graph2tree",
                "-res",
                "0.05",
                "-compressML",
                "-i",
                "a"
            ]),
            [
                "ob",
                "--quiet",
                "graph2tree",
                "--res",
                "0.05",
                "--compressML",
                "-i",
                "a"
            ]
        );
        assert_eq!(t(&["ob", "info", "-res"]), ["ob", "info", "-res"]);
    }
}
