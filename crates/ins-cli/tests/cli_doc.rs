//! `docs/cli.md` is clap's definition of every command and flag: this test
//! fails when the page differs (rewrite it with `INS_UPDATE_DOCS=1`).

#![allow(clippy::unwrap_used, clippy::expect_used)]

use clap::CommandFactory;

#[test]
fn docs_cli_md_is_the_clap_definition() {
    let page = ins_cli::cli_doc::markdown(&ins_cli::Cli::command());
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../docs/cli.md");
    if std::env::var_os("INS_UPDATE_DOCS").is_some() {
        std::fs::write(&path, &page).unwrap();
    }
    let on_disk = std::fs::read_to_string(&path).unwrap_or_default();
    assert!(
        on_disk == page,
        "docs/cli.md differs from the clap definitions; regenerate it with\n  \
         INS_UPDATE_DOCS=1 cargo test -p ins-cli --test cli_doc\nand commit it"
    );
}
