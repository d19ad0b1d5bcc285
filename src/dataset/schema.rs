//! The label schema (`labels/schema.toml`), embedded in the binary.
//!
//! The writer stores exactly the fields listed there, with their declared dtype, unit and class
//! names; [`LabelSchema::markdown`] renders the table that documents them for users (README).

use serde::Deserialize;

use crate::error::{Error, Result};

/// The schema file shipped with the crate.
pub const SCHEMA_TOML: &str = include_str!("../../labels/schema.toml");

/// Storage type of a label column.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Dtype {
    /// 32-bit signed integer (enumerations, indices with −1 for "none").
    I32,
    /// 64-bit unsigned integer (run ids, seeds, sample positions).
    U64,
    /// 64-bit float (physical quantities).
    F64,
}

impl Dtype {
    /// Name as written in the schema.
    pub fn name(self) -> &'static str {
        match self {
            Dtype::I32 => "i32",
            Dtype::U64 => "u64",
            Dtype::F64 => "f64",
        }
    }
}

/// One label field.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FieldSpec {
    /// Dataset name under /labels.
    pub name: String,
    /// Storage type.
    pub dtype: Dtype,
    /// Unit ("" for dimensionless indices and enumerations, "1" for ratios).
    pub unit: String,
    /// Class names of an enumeration (stored value = index).
    #[serde(default)]
    pub class_names: Vec<String>,
    /// What the field means.
    pub description: String,
}

/// Bins of the severity classes.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SeverityBins {
    /// Faulted samples with severity below this are `incipient`.
    pub incipient_below: f64,
    /// Faulted samples with severity at or above this are `severe`; in between `moderate`.
    pub severe_from: f64,
}

/// Severity classes (values of `severity_class`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum SeverityClass {
    /// No fault.
    Healthy = 0,
    /// Severity below `incipient_below`.
    Incipient = 1,
    /// In between.
    Moderate = 2,
    /// Severity at or above `severe_from`.
    Severe = 3,
}

impl SeverityBins {
    /// Class of a sample: healthy when not faulted, else by the bins.
    pub fn classify(&self, faulted: bool, severity: f64) -> SeverityClass {
        if !faulted {
            SeverityClass::Healthy
        } else if severity < self.incipient_below {
            SeverityClass::Incipient
        } else if severity < self.severe_from {
            SeverityClass::Moderate
        } else {
            SeverityClass::Severe
        }
    }
}

/// The whole label schema.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LabelSchema {
    /// Version of the file format (root attribute `schema_version`).
    pub schema_version: String,
    /// Severity bins.
    pub severity_classes: SeverityBins,
    /// Fields in storage order.
    #[serde(rename = "field")]
    pub fields: Vec<FieldSpec>,
}

impl LabelSchema {
    /// Parse a schema and check it (unique names, enumerations are i32, bins ordered in (0, 1]).
    pub fn parse(text: &str) -> Result<Self> {
        let s: LabelSchema = toml::from_str(text).map_err(|e| {
            Error::input("labels/schema.toml", e.message().replace('\n', " ")).in_file("labels")
        })?;
        let b = s.severity_classes;
        if !(b.incipient_below > 0.0 && b.incipient_below < b.severe_from && b.severe_from <= 1.0) {
            return Err(Error::input(
                "labels/schema.toml: severity_classes",
                "need 0 < incipient_below < severe_from <= 1",
            ));
        }
        for (i, f) in s.fields.iter().enumerate() {
            if s.fields[..i].iter().any(|g| g.name == f.name) {
                return Err(Error::input(
                    "labels/schema.toml: field",
                    format!("duplicate field name '{}'", f.name),
                ));
            }
            if !f.class_names.is_empty() && f.dtype != Dtype::I32 {
                return Err(Error::input(
                    format!("labels/schema.toml: field {}", f.name),
                    "enumerations (class_names) must have dtype i32",
                ));
            }
        }
        Ok(s)
    }

    /// The schema shipped with the crate.
    pub fn builtin() -> &'static LabelSchema {
        static SCHEMA: std::sync::OnceLock<LabelSchema> = std::sync::OnceLock::new();
        SCHEMA.get_or_init(|| LabelSchema::parse(SCHEMA_TOML).expect("labels/schema.toml is valid"))
    }

    /// A field by name.
    pub fn field(&self, name: &str) -> Option<&FieldSpec> {
        self.fields.iter().find(|f| f.name == name)
    }

    /// Class names of an enumeration field (empty when the field is not an enumeration).
    pub fn class_names(&self, name: &str) -> &[String] {
        self.field(name).map(|f| &f.class_names[..]).unwrap_or(&[])
    }

    /// The README section documenting the labels: a Markdown table (field, type, unit, classes,
    /// meaning) and the severity bins.
    pub fn markdown(&self) -> String {
        let esc = |s: &str| s.replace('|', "\\|");
        let mut out = String::new();
        out.push_str(&format!(
            "### Labels (schema {}, `labels/schema.toml`)\n\n\
             One 1-D dataset `/labels/<field>` per field, one entry per sample. Enumerations are \
             stored as integers; the attribute `class_names` maps value → name.\n\n\
             | field | type | unit | classes | meaning |\n|---|---|---|---|---|\n",
            self.schema_version
        ));
        for f in &self.fields {
            let classes = f
                .class_names
                .iter()
                .enumerate()
                .map(|(i, c)| format!("{i} = {c}"))
                .collect::<Vec<_>>()
                .join(", ");
            out.push_str(&format!(
                "| `{}` | {} | {} | {} | {} |\n",
                f.name,
                f.dtype.name(),
                if f.unit.is_empty() { "–" } else { &f.unit },
                if classes.is_empty() {
                    "–".to_string()
                } else {
                    esc(&classes)
                },
                esc(&f.description)
            ));
        }
        let b = self.severity_classes;
        out.push_str(&format!(
            "\nSeverity classes of faulted samples: incipient if severity < {}, moderate if {} ≤ \
             severity < {}, severe if severity ≥ {}; healthy samples are class healthy.\n",
            b.incipient_below, b.incipient_below, b.severe_from, b.severe_from
        ));
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn builtin_schema_has_every_design_field() {
        let s = LabelSchema::builtin();
        for name in [
            "fault_component",
            "planet_index",
            "tooth_index",
            "q0_mm",
            "wc_ratio",
            "q2_mm",
            "angle_deg",
            "severity",
            "severity_class",
            "speed_rpm",
            "torque_nm",
            "speed_profile",
            "unit_id",
            "run_id",
            "window_index",
        ] {
            assert!(s.field(name).is_some(), "schema lacks {name}");
        }
        assert_eq!(
            s.class_names("fault_component"),
            ["healthy", "sun", "planet", "ring"]
        );
        assert_eq!(
            s.class_names("severity_class"),
            ["healthy", "incipient", "moderate", "severe"]
        );
    }

    #[test]
    fn markdown_lists_every_field_and_class() {
        let s = LabelSchema::builtin();
        let md = s.markdown();
        for f in &s.fields {
            assert!(
                md.contains(&format!("| `{}` |", f.name)),
                "{} missing",
                f.name
            );
            for c in &f.class_names {
                assert!(md.contains(c.as_str()), "class {c} missing");
            }
        }
        assert!(md.contains(&s.severity_classes.severe_from.to_string()));
        // one table row per field
        assert_eq!(md.matches("\n| `").count(), s.fields.len());
    }

    #[test]
    fn severity_bins_classify() {
        let b = LabelSchema::builtin().severity_classes;
        assert_eq!(b.classify(false, 0.9), SeverityClass::Healthy);
        assert_eq!(b.classify(true, 0.0), SeverityClass::Incipient);
        assert_eq!(b.classify(true, b.incipient_below), SeverityClass::Moderate);
        assert_eq!(b.classify(true, b.severe_from), SeverityClass::Severe);
    }

    #[test]
    fn bad_schema_is_refused() {
        // Bins out of order (incipient_below above severe_from), whatever the shipped values.
        let bad: String = SCHEMA_TOML
            .lines()
            .map(|l| {
                if l.starts_with("incipient_below =") {
                    "incipient_below = 0.9".to_string()
                } else {
                    l.to_string()
                }
            })
            .collect::<Vec<_>>()
            .join("\n");
        assert_ne!(
            bad.trim(),
            SCHEMA_TOML.trim(),
            "the schema must set incipient_below"
        );
        assert!(LabelSchema::parse(&bad).is_err());
        let dup = format!(
            "{SCHEMA_TOML}\n[[field]]\nname = \"run_id\"\ndtype = \"u64\"\nunit = \"\"\ndescription = \"x\"\n"
        );
        assert!(LabelSchema::parse(&dup).is_err());
    }
}
