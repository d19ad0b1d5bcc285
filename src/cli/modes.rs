//! `gearsynth modes --config F [--json]`: natural frequencies and Lin & Parker mode families of
//! the mean-stiffness model (Chen & Shao 2013 Eq. 4, Table 3).

use std::path::PathBuf;

use serde::Serialize;

use crate::config::ConfigFile;
use crate::error::Result;
use crate::model::{mean_mesh_stiffness, modes, PlanetaryModel};

/// Arguments of `gearsynth modes`.
#[derive(Debug, clap::Args)]
pub struct ModesArgs {
    /// Config file (TOML) with a `[gearbox]` section.
    #[arg(long)]
    pub config: PathBuf,
    /// Print JSON: {"modes": [{"freq_hz", "kind", "multiplicity"}]} sorted, 0 Hz rigid body first.
    #[arg(long)]
    pub json: bool,
}

#[derive(Serialize)]
struct JsonMode {
    freq_hz: f64,
    kind: &'static str,
    multiplicity: usize,
}

#[derive(Serialize)]
struct JsonOut {
    modes: Vec<JsonMode>,
    mean_mesh_stiffness_n_per_m: [f64; 2],
}

/// Run `gearsynth modes`.
pub fn run(args: &ModesArgs) -> Result<()> {
    let src = args.config.display().to_string();
    let cfg = ConfigFile::load(&args.config)?;
    let gb = cfg.gearbox().map_err(|e| e.in_file(&src))?;
    let (ksp, krp) = mean_mesh_stiffness(&gb).map_err(|e| e.in_file(&src))?;
    let model = PlanetaryModel::new(&gb, ksp, krp)?;
    let ms = modes(&model)?;
    if args.json {
        let out = JsonOut {
            modes: ms
                .iter()
                .map(|m| JsonMode {
                    freq_hz: m.freq_hz,
                    kind: m.kind.json_name(),
                    multiplicity: m.multiplicity,
                })
                .collect(),
            mean_mesh_stiffness_n_per_m: [ksp, krp],
        };
        println!(
            "{}",
            serde_json::to_string_pretty(&out).expect("modes serialise")
        );
    } else {
        println!(
            "{} planets, {} DOF; mean mesh stiffness k_sp = {:.4e} N/m, k_rp = {:.4e} N/m",
            gb.planets, model.ndof, ksp, krp
        );
        println!(
            "{:>4}  {:>11}  {:<14} {:>4}",
            "#", "freq (Hz)", "kind", "mult"
        );
        for (i, m) in ms.iter().enumerate() {
            let kind = match m.kind {
                crate::model::ModeKind::RigidBody => "rigid body",
                k => k.json_name(),
            };
            println!(
                "{:>4}  {:>11.1}  {:<14} {:>4}",
                i, m.freq_hz, kind, m.multiplicity
            );
        }
    }
    Ok(())
}
