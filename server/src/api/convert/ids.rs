//! The ids a request names (rig, controller, run, lease, sweep, tuning, preset): checked
//! before any lookup, so that a daemon message quoting one quotes at most
//! [`MAX_ID_BYTES`] printable bytes. The check is what makes a request's id one of the
//! daemon's id types ([`crate::daemon::ids`]).

use super::FieldErrors;
use crate::daemon::Id;

/// The longest id a request may carry, bytes.
pub const MAX_ID_BYTES: usize = 128;

/// `value` as the id in `field`: empty (none given: the daemon says what that means for
/// the field), or at most [`MAX_ID_BYTES`] bytes of printable ASCII without space (`!`
/// 0x21 to `~` 0x7E). The rule quotes the id's length or the offending byte, never the
/// id itself.
pub fn id<I: Id>(field: &str, value: String) -> Result<I, FieldErrors> {
    if value.len() > MAX_ID_BYTES {
        return Err(FieldErrors::new(
            field,
            format!(
                "an id is at most {MAX_ID_BYTES} bytes, got {} bytes",
                value.len()
            ),
        ));
    }
    if let Some(at) = value.bytes().position(|b| !b.is_ascii_graphic()) {
        return Err(FieldErrors::new(
            field,
            format!(
                "an id is printable ASCII without space (`!` to `~`), got byte 0x{:02X} at offset {at}",
                value.as_bytes()[at]
            ),
        ));
    }
    Ok(I::from_checked(value))
}

/// [`id`] for a field where empty means none.
pub fn optional_id<I: Id>(field: &str, value: String) -> Result<Option<I>, FieldErrors> {
    let id = id::<I>(field, value)?;
    Ok((!id.as_ref().is_empty()).then_some(id))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::daemon::{LeaseId, RigId, RunId};

    #[test]
    fn ids_are_short_printable_ascii_and_never_echoed() {
        assert_eq!(
            id::<RunId>("run_id", "run-7".into()).map(String::from),
            Ok("run-7".to_owned())
        );
        assert_eq!(
            id::<RunId>("run_id", String::new()).map(String::from),
            Ok(String::new())
        );
        assert_eq!(optional_id::<LeaseId>("lease_id", String::new()), Ok(None));
        let longest = "x".repeat(MAX_ID_BYTES);
        assert_eq!(
            id::<RigId>("rig_id", longest.clone()).map(String::from),
            Ok(longest)
        );
        let long = id::<RunId>("run_id", "r".repeat(10_240))
            .unwrap_err()
            .to_string();
        assert_eq!(long, "run_id: an id is at most 128 bytes, got 10240 bytes");
        for (bad, byte, at) in [
            ("run 1", 0x20, 3),
            ("run-\n", 0x0A, 4),
            ("rün", 0xC3, 1),
            ("\u{7f}", 0x7F, 0),
        ] {
            assert_eq!(
                id::<LeaseId>("lease_id", bad.into())
                    .unwrap_err()
                    .to_string(),
                format!(
                    "lease_id: an id is printable ASCII without space (`!` to `~`), got byte 0x{byte:02X} at offset {at}"
                )
            );
        }
    }
}
