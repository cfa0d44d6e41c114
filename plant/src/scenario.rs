//! Reading the plant's part of a scenario file (robot, `[terrain]`, `[plant]`), e.g.:
//!
//! ```toml
//! robot = "tekken2"
//! [plant]
//! internal_step = 2e-4
//! [terrain.ground]
//! pitch_deg = 4.0
//! [[terrain.feature]]
//! kind = "step"
//! at = 1.0
//! height = 0.02
//! ```
//! Errors name the file, the dotted key and the reason.

use serde::de::DeserializeOwned;

use crate::error::ScenarioError;
use crate::terrain::{Terrain, TerrainSpec};
#[cfg(test)]
use {crate::config::PlantConfig, serde::Deserialize};

/// Parses TOML into `T`, naming the key at fault on error.
pub fn parse_toml<T: DeserializeOwned>(text: &str, file: &str) -> Result<T, ScenarioError> {
    let de =
        toml::Deserializer::parse(text).map_err(|e| ScenarioError::new(file, "-", e.message()))?;
    serde_path_to_error::deserialize(de).map_err(|e| {
        let key = e.path().to_string();
        let key = if key == "." { "-".into() } else { key };
        ScenarioError::new(file, key, e.into_inner().message())
    })
}

/// Builds a terrain from its spec, turning a bad feature into an error that names the file and key.
pub fn build_terrain(spec: &TerrainSpec, file: &str) -> Result<Terrain, ScenarioError> {
    Terrain::new(spec.clone()).map_err(|e| {
        // The terrain names a feature from the scenario's top (`terrain.feature[2]`), its own tables from inside.
        let e = if e.key.starts_with("terrain.") {
            e
        } else {
            e.under("terrain")
        };
        ScenarioError::in_file(file, e)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The plant's part of a scenario, as a runner embeds it.
    #[derive(Debug, Default, Deserialize)]
    #[serde(deny_unknown_fields, default)]
    struct PlantSetup {
        robot: String,
        terrain: TerrainSpec,
        #[allow(dead_code)]
        plant: PlantConfig,
    }

    #[test]
    fn a_scenario_with_features_parses() {
        let text = "robot = \"tekken\"\n[terrain.ground]\nroll_deg = 4.0\n[[terrain.feature]]\nkind = \"box\"\ncenter = [1.0, 0.0, 0.01]\nsize = [0.04, 1.0, 0.02]\n";
        let s: PlantSetup = parse_toml(text, "a.toml").unwrap();
        assert_eq!(s.robot, "tekken");
        assert_eq!(s.terrain.features.len(), 1);
        build_terrain(&s.terrain, "a.toml").unwrap();
    }

    #[test]
    fn errors_name_file_key_and_reason() {
        let e = parse_toml::<PlantSetup>("[terrain.material]\nstifness = 3.0\n", "bad.toml")
            .unwrap_err();
        assert_eq!(
            (e.file.as_str(), e.fault.key.as_str()),
            ("bad.toml", "terrain.material.stifness")
        );
        assert!(e.fault.reason.contains("stifness"), "{e}");
        let e = parse_toml::<PlantSetup>(
            "[[terrain.feature]]\nkind = \"step\"\nat = \"far\"\nheight = 0.1\n",
            "bad.toml",
        )
        .unwrap_err();
        // Tagged features are buffered before they are typed, so the path stops at the feature; the reason shows the value.
        assert_eq!(e.fault.key, "terrain.feature[0]", "{e}");
        assert!(e.fault.reason.contains("\"far\""), "{e}");
        let e = parse_toml::<PlantSetup>("[[terrain.feature]]\nkind = \"cliff\"\n", "bad.toml")
            .unwrap_err();
        assert!(e.fault.reason.contains("cliff"), "{e}");
        let s: PlantSetup = parse_toml(
            "[[terrain.feature]]\nkind = \"bump\"\nat = 1.0\nheight = 0.02\nlength = 0.0\n",
            "b.toml",
        )
        .unwrap();
        let e = build_terrain(&s.terrain, "b.toml").unwrap_err();
        assert_eq!(
            e.to_string(),
            "b.toml: terrain.feature[0].length: must be finite and > 0, got 0"
        );
        // The terrain's own tables are named from the scenario's top too.
        let mut s = s;
        s.terrain.features.clear();
        s.terrain.material.stiffness = -1.0;
        let e = build_terrain(&s.terrain, "b.toml").unwrap_err();
        assert_eq!(
            e.to_string(),
            "b.toml: terrain.material.stiffness: must be > 0, got -1"
        );
        let e = parse_toml::<PlantSetup>("robot = [", "broken.toml").unwrap_err();
        assert_eq!(e.fault.key, "-");
    }
}
