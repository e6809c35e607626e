//! The daemon's ids as types: a rig, run, controller, lease, sweep, tuning or preset id
//! is made only where a request's id is parsed (`api::convert::id`) or where the daemon
//! mints one, so a function that takes a [`RigId`] cannot be handed a run's. Each names
//! its kind ([`Id::KIND`]), which is what NOT_FOUND says (`DaemonError::not_found`).
//!
//! On disk and on the wire an id is its text: `#[serde(transparent)]`, so the files
//! written before these types read as they did. Each dereferences to `str` and borrows
//! as one, so a map keyed by id is looked up by `&str` and an id prints as its text.

use std::borrow::Borrow;
use std::fmt;
use std::ops::Deref;

use serde::{Deserialize, Serialize};

use super::DaemonError;

/// What every id type shares.
pub trait Id: Sized + AsRef<str> {
    /// The kind as messages name it: `rig`, `run`, `controller`, `lease`, `sweep`,
    /// `tuning`, `preset`.
    const KIND: &'static str;

    /// The id of this text, as checked by whoever parsed or minted it.
    fn from_checked(text: String) -> Self;

    /// NOT_FOUND: there is no such id of this kind.
    fn not_found(&self) -> DaemonError {
        DaemonError::not_found::<Self>(self.as_ref())
    }
}

macro_rules! id_type {
    ($(#[$doc:meta])* $name:ident, $kind:literal) => {
        $(#[$doc])*
        #[derive(Clone, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
        #[serde(transparent)]
        pub struct $name(String);

        impl Id for $name {
            const KIND: &'static str = $kind;

            fn from_checked(text: String) -> Self {
                $name(text)
            }
        }

        impl $name {
            /// The id's text.
            pub fn as_str(&self) -> &str {
                &self.0
            }

            /// The id's text, owned (for a file format or a proto message).
            pub fn into_string(self) -> String {
                self.0
            }
        }

        impl Deref for $name {
            type Target = str;

            fn deref(&self) -> &str {
                &self.0
            }
        }

        impl AsRef<str> for $name {
            fn as_ref(&self) -> &str {
                &self.0
            }
        }

        impl Borrow<str> for $name {
            fn borrow(&self) -> &str {
                &self.0
            }
        }

        impl fmt::Display for $name {
            fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str(&self.0)
            }
        }

        impl From<$name> for String {
            fn from(id: $name) -> String {
                id.0
            }
        }

        impl PartialEq<str> for $name {
            fn eq(&self, other: &str) -> bool {
                self.0 == other
            }
        }

        impl PartialEq<$name> for String {
            fn eq(&self, other: &$name) -> bool {
                *self == other.0
            }
        }

        impl PartialEq<&str> for $name {
            fn eq(&self, other: &&str) -> bool {
                self.0 == *other
            }
        }
    };
}

id_type!(
    /// A configured rig's id (`rigs.<id>` in the configuration).
    RigId,
    "rig"
);
id_type!(
    /// A run's id, minted by the catalog from the start time.
    RunId,
    "run"
);
id_type!(
    /// A controller's id, minted at CreateController (`ctl-N`).
    ControllerId,
    "controller"
);
id_type!(
    /// A lease's id, minted at AcquireLease (`lease-N`).
    LeaseId,
    "lease"
);
id_type!(
    /// A sweep's id, minted at StartSweep.
    SweepId,
    "sweep"
);
id_type!(
    /// A tuning's id, minted at StartTuning.
    TuningId,
    "tuning"
);
id_type!(
    /// A preset's name, given by the tuning that saved it.
    PresetId,
    "preset"
);

#[cfg(test)]
mod tests {
    use std::collections::BTreeMap;

    use super::*;

    #[test]
    fn an_id_not_found_names_its_kind_from_its_type() {
        let lease = LeaseId::from_checked("lease-7".into());
        assert_eq!(lease.not_found().to_string(), "lease `lease-7` not found");
        assert_eq!(
            DaemonError::not_found::<SweepId>("sw-1").to_string(),
            "sweep `sw-1` not found"
        );
        assert_eq!(
            DaemonError::not_found::<PresetId>("fast"),
            DaemonError::NotFound {
                kind: "preset",
                id: "fast".into()
            }
        );
    }

    #[test]
    fn ids_are_their_text_on_disk_and_in_maps() {
        let rig = RigId::from_checked("sim0".into());
        assert_eq!(serde_json::to_string(&rig).unwrap(), "\"sim0\"");
        let back: RigId = serde_json::from_str("\"sim0\"").unwrap();
        assert_eq!(back, rig);
        let mut by_id = BTreeMap::new();
        by_id.insert(rig.clone(), 3);
        assert_eq!(by_id.get("sim0"), Some(&3));
        assert_eq!(rig, "sim0");
        assert_eq!(format!("rig `{rig}`"), "rig `sim0`");
        assert_eq!(rig.len(), 4);
        assert_eq!(String::from(rig), "sim0");
    }
}
