//! The committed benchmark-v2 cards belong to the committed recipes and to this generator: each
//! card (rendered by `gearsynth inspect --card` from a file built from its recipe) names the
//! SHA-256 of that recipe's exact text and the current generator version, shows an OK audit,
//! and carries both baselines (feature and CNN). A recipe edited, or a version bumped, without
//! rebuilding the file and re-rendering the card fails here.

use sha2::{Digest, Sha256};

#[test]
fn benchmark_v2_cards_match_their_recipes_and_this_generator() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("datasets");
    let generator = gearsynth::dataset::writer::generator();
    for tier in ["easy", "shift", "incipient"] {
        let recipe = std::fs::read(root.join(format!("benchmark-v2-{tier}.toml"))).unwrap();
        let card = std::fs::read_to_string(root.join(format!("benchmark-v2-{tier}.md")))
            .unwrap_or_else(|e| panic!("card of tier {tier}: {e}"));
        let sha: String = Sha256::digest(&recipe)
            .iter()
            .map(|b| format!("{b:02x}"))
            .collect();
        for needle in [
            format!("sha256 `{sha}`"),
            format!("| generator | {generator} "),
            "| audit | OK".to_string(),
            "**features** — `python examples/python/baseline_classifier.py".to_string(),
            "**cnn1d (raw /signals/vibration)** — `python examples/python/cnn_baseline.py"
                .to_string(),
        ] {
            assert!(
                card.contains(&needle),
                "datasets/benchmark-v2-{tier}.md lacks '{needle}': rebuild the file from its \
                 recipe and re-render the card (commands in the recipe's header)"
            );
        }
        // The test part of every built split holds at least 50 runs of each severity class.
        let mut header: Vec<String> = Vec::new();
        let mut tests = 0;
        for line in card.lines() {
            let cells: Vec<String> = line.split('|').map(|c| c.trim().to_string()).collect();
            if line.starts_with("| part |") {
                header = cells;
            } else if line.starts_with("| test |") {
                tests += 1;
                for (name, value) in header.iter().zip(&cells) {
                    if ["healthy", "incipient", "moderate", "severe"].contains(&name.as_str()) {
                        let n: u64 = value.parse().unwrap();
                        assert!(n >= 50, "tier {tier}: {n} test runs of {name}: {line}");
                    }
                }
            }
        }
        assert!(tests >= 1, "tier {tier}: no split table on the card");
    }
}
