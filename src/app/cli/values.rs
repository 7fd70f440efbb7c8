//! The scene's and the recorder's enums as command-line values. Their names
//! are the ones scene files and reports use (`Method::name`, …): the scene
//! layer knows no command-line library, so the mapping lives here.

use crate::scene::{Method, SubstrateKind};
use clap::ValueEnum;
use clap::builder::PossibleValue;

impl ValueEnum for Method {
    fn value_variants<'a>() -> &'a [Self] {
        &Method::ALL
    }

    fn to_possible_value(&self) -> Option<PossibleValue> {
        let help = match self {
            Method::Ca => "Geometric critical-angle deposition (paper §II A, Fig. 5a)",
            Method::Cd => "Contact-dynamics deposition of the same release sequence (Fig. 5c)",
            Method::CaRelax => "CA packing relaxed by contact dynamics until static (Fig. 5b)",
        };
        Some(PossibleValue::new(self.name()).help(help))
    }
}

impl ValueEnum for SubstrateKind {
    fn value_variants<'a>() -> &'a [Self] {
        &SubstrateKind::ALL
    }

    fn to_possible_value(&self) -> Option<PossibleValue> {
        let help = match self {
            SubstrateKind::Row => {
                "A row of fixed contiguous disks with centres at y = r (the paper's)"
            }
            SubstrateKind::Floor => "A flat floor line at y = 0",
        };
        Some(PossibleValue::new(self.name()).help(help))
    }
}

#[cfg(feature = "rerun")]
impl ValueEnum for crate::record::Level {
    fn value_variants<'a>() -> &'a [Self] {
        &crate::record::Level::ALL
    }

    fn to_possible_value(&self) -> Option<PossibleValue> {
        use crate::record::Level;
        let help = match self {
            Level::Particles => "One frame per deposited disk: the bed, the running metrics",
            Level::Steps => {
                "Also every CA relaxation step and every CD time step (falling disk, rules, \
                 moving disks, solver scalars, contact network)"
            }
            Level::Iterations => "Also every Gauss–Seidel sweep (residual and impulses)",
        };
        Some(PossibleValue::new(self.name()).help(help))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The command line accepts exactly the names the scene file uses.
    #[test]
    fn command_line_names_are_the_scene_file_names() {
        for m in Method::ALL {
            let json = serde_json::to_string(&m).unwrap();
            assert_eq!(json, format!("\"{}\"", m.name()));
            assert_eq!(Method::from_str(m.name(), false), Ok(m));
        }
        for k in SubstrateKind::ALL {
            let json = serde_json::to_string(&k).unwrap();
            assert_eq!(json, format!("\"{}\"", k.name()));
            assert_eq!(SubstrateKind::from_str(k.name(), false), Ok(k));
        }
    }
}
