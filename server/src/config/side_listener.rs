//! The rule the side listeners (`[metrics]`, `[foxglove]`) share: they serve without
//! authentication, so a non-loopback address needs the section's `allow_remote`.

use ckcm_control::FieldErrors;
use std::net::SocketAddr;

/// Records the rule a side listener at `listen` breaks, if any, as `section.listen: …`.
pub(super) fn validate(
    section: &str,
    enabled: bool,
    listen: SocketAddr,
    allow_remote: bool,
    what: &str,
    errors: &mut FieldErrors,
) {
    if enabled && !listen.ip().is_loopback() && !allow_remote {
        errors.push(
            format!("{section}.listen"),
            format!(
                "`{listen}` is not a loopback address and {what} has no \
             authentication: anyone who can reach the port could read it; set \
             {section}.allow_remote = true to serve it anyway (or tunnel, docs/{section}.md)"
            ),
        );
    }
}
