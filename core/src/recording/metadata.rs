//! The recording's metadata records: the robot description and the simulation truth.
//!
//! Each is an MCAP metadata record whose map holds one entry, `json`, the JSON of the
//! struct (serde). The writer puts them right after the file header, before any chunk,
//! so a recording whose writer was killed still carries them.

use std::collections::BTreeMap;

use serde::Serialize;
use serde::de::DeserializeOwned;

/// Name of the metadata record holding the [`crate::robot::RobotDescription`].
pub const ROBOT_METADATA: &str = "scantwin.robot";

/// Name of the metadata record holding the [`crate::truth::SimulationTruth`] (simulations
/// only).
pub const TRUTH_METADATA: &str = "scantwin.truth";

/// The key of the JSON text in both records.
pub const JSON_KEY: &str = "json";

/// The metadata record `name` holding `value` as JSON.
pub(crate) fn to_record<T: Serialize>(
    name: &str,
    value: &T,
) -> Result<mcap::records::Metadata, serde_json::Error> {
    let json = serde_json::to_string(value)?;
    Ok(mcap::records::Metadata {
        name: name.to_owned(),
        metadata: BTreeMap::from([(JSON_KEY.to_owned(), json)]),
    })
}

/// The value a metadata record holds, or why it does not.
pub(crate) fn from_record<T: DeserializeOwned>(
    record: &mcap::records::Metadata,
) -> Result<T, String> {
    let json = record
        .metadata
        .get(JSON_KEY)
        .ok_or_else(|| format!("no `{JSON_KEY}` key"))?;
    serde_json::from_str(json).map_err(|e| format!("bad JSON under `{JSON_KEY}`: {e}"))
}
