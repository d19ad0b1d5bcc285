//! The README documents what the code does: the label table is the rendering of
//! labels/schema.toml, and the commands it shows exist.

const README: &str = include_str!("../README.md");

#[test]
fn readme_holds_the_rendered_label_schema() {
    let md = gearsynth::dataset::LabelSchema::builtin().markdown();
    assert!(
        README.contains(md.trim()),
        "README.md is out of date with labels/schema.toml: run `cargo run --example label_table` \
         and paste its output into the Labels section"
    );
}

#[test]
fn readme_quick_start_names_existing_files() {
    for path in [
        "datasets/quickstart.toml",
        "datasets/chen2013.toml",
        "datasets/benchmark-v1.toml",
    ] {
        assert!(README.contains(path), "README does not mention {path}");
        assert!(
            std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
                .join(path)
                .exists(),
            "{path} is named in the README but missing"
        );
    }
    assert!(
        README.contains("cargo test"),
        "README must give the test command"
    );
}
