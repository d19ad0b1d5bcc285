//! Print the label schema (labels/schema.toml) as the Markdown table of the README.
//!
//! `cargo run --example label_table` — tests/readme.rs checks that the README holds exactly
//! this rendering.

fn main() {
    print!("{}", gearsynth::dataset::LabelSchema::builtin().markdown());
}
