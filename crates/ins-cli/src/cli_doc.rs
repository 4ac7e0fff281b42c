//! `docs/cli.md`: every subcommand and flag as clap defines them, rendered as
//! Markdown tables. The test `tests/cli_doc.rs` fails when the page differs
//! from this rendering (and rewrites it with `INS_UPDATE_DOCS=1`).

use clap::{Arg, ArgAction, Command};
use std::fmt::Write as _;

/// The whole page.
pub fn markdown(cli: &Command) -> String {
    let mut out = String::new();
    out.push_str("# Command line\n\n");
    out.push_str(
        "Generated from the clap definitions of `ins-cli` (the test `crates/ins-cli/tests/cli_doc.rs`\n\
         checks it; `INS_UPDATE_DOCS=1 cargo test -p ins-cli --test cli_doc` rewrites it).\n\
         `ins-cli COMMAND --help` prints the same. One meaning per flag: `-o`/`--out` is always a\n\
         file, `--out-dir` a folder; `--rate` is a device's line rate, `--model-rate` a network's.\n",
    );
    for sub in cli.get_subcommands().filter(|s| !s.is_hide_set() && s.get_name() != "help") {
        let _ = write!(out, "\n## `ins-cli {}`\n\n", sub.get_name());
        if let Some(about) = sub.get_about() {
            let _ = writeln!(out, "{}\n", one_line(&about.to_string()));
        }
        out.push_str("| argument | value | default | meaning |\n|---|---|---|---|\n");
        for arg in sub.get_arguments().filter(|a| !a.is_hide_set()) {
            let _ = writeln!(
                out,
                "| {} | {} | {} | {} |",
                name(arg),
                value(arg),
                default(arg),
                cell(&arg.get_long_help().or(arg.get_help()).map(|h| h.to_string()).unwrap_or_default())
            );
        }
    }
    out
}

fn name(arg: &Arg) -> String {
    if arg.is_positional() {
        let v = arg
            .get_value_names()
            .and_then(|v| v.first())
            .map_or_else(|| arg.get_id().to_string(), |v| v.to_string());
        let v = if arg.is_required_set() { v } else { format!("[{v}]") };
        return format!("`{v}`");
    }
    let mut names = Vec::new();
    if let Some(s) = arg.get_short() {
        names.push(format!("`-{s}`"));
    }
    if let Some(l) = arg.get_long() {
        names.push(format!("`--{l}`"));
    }
    names.join(", ")
}

fn value(arg: &Arg) -> String {
    if matches!(arg.get_action(), ArgAction::SetTrue | ArgAction::SetFalse | ArgAction::Count) {
        return String::new();
    }
    let possible: Vec<String> = arg
        .get_possible_values()
        .iter()
        .filter(|p| !p.is_hide_set())
        .map(|p| p.get_name().to_string())
        .collect();
    if !possible.is_empty() {
        return possible.join(" \\| ");
    }
    if arg.is_positional() {
        return String::new();
    }
    cell(
        &arg.get_value_names()
            .map(|v| v.iter().map(|n| n.to_string()).collect::<Vec<_>>().join(" "))
            .unwrap_or_default(),
    )
}

fn default(arg: &Arg) -> String {
    let d: Vec<String> = arg.get_default_values().iter().map(|v| v.to_string_lossy().into_owned()).collect();
    if d.is_empty() || matches!(arg.get_action(), ArgAction::SetTrue | ArgAction::SetFalse) {
        String::new()
    } else {
        format!("`{}`", d.join(","))
    }
}

fn one_line(s: &str) -> String {
    s.split_whitespace().collect::<Vec<_>>().join(" ")
}

fn cell(s: &str) -> String {
    one_line(s).replace('|', "\\|")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_page_lists_every_visible_flag_once_and_no_hidden_one() {
        let cmd = <crate::Cli as clap::CommandFactory>::command();
        let page = markdown(&cmd);
        assert!(page.contains("\n## `ins-cli replay`\n"));
        assert!(
            page.contains("| `--mode` | uog \\| sillystatus \\| ann \\| ann-sillystatus \\| zupt \\| eskf |")
        );
        assert!(page.contains("| `--model-rate` | HZ | `86` |"));
        // the hidden refusals of old usages stay out
        let train = page.split("## `ins-cli train`").nth(1).unwrap_or_default();
        let train = train.split("\n## ").next().unwrap_or_default();
        assert!(!train.contains("| `--rate` |"), "{train}");
        let record = page.split("## `ins-cli record`").nth(1).unwrap_or_default();
        let record = record.split("\n## ").next().unwrap_or_default();
        for flag in ["--mode", "--model", "--profile", "--align"] {
            assert!(!record.contains(&format!("`{flag}`")), "record lists {flag}");
        }
    }
}
