//! `[auth]`: the bearer tokens, each with a name and a typed [`Role`], given inline or
//! by environment variable; kept as [`Secret`]s that never print.

use ckcm_control::FieldErrors;
use std::collections::HashMap;

use serde::{Deserialize, Serialize};

use crate::auth::Role;

/// Shortest token accepted.
pub const MIN_TOKEN_CHARS: usize = 16;

/// A secret string: deserialized as written, but printed (Debug, Serialize) redacted.
#[derive(Clone, PartialEq, Eq, Deserialize)]
#[serde(transparent)]
pub struct Secret(String);

impl Secret {
    /// Wraps a value.
    pub fn new(value: impl Into<String>) -> Self {
        Self(value.into())
    }

    /// The value itself; only for comparing tokens.
    pub fn expose(&self) -> &str {
        &self.0
    }
}

impl std::fmt::Debug for Secret {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("\"<redacted>\"")
    }
}

impl Serialize for Secret {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str("<redacted>")
    }
}

/// `[[auth.tokens]]`: one bearer token, given inline or by environment variable.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TokenConfig {
    /// Who holds it (logged on denials, seen by handlers).
    pub name: String,
    /// What it may do (`viewer` or `operator` in the file).
    pub role: Role,
    /// The token itself.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub token: Option<Secret>,
    /// Name of the environment variable holding the token.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub token_env: Option<String>,
    /// The value of `token_env`, read at load.
    #[serde(skip)]
    pub resolved: Option<Secret>,
}

impl TokenConfig {
    /// The token, whichever way it was given.
    pub fn secret(&self) -> Option<&Secret> {
        self.token.as_ref().or(self.resolved.as_ref())
    }
}

/// `[auth]`: no tokens means authentication is off.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct AuthConfig {
    /// The bearer tokens.
    pub tokens: Vec<TokenConfig>,
}

impl AuthConfig {
    /// The configured tokens as `(name, role, token)`, for the authenticator; a token
    /// without a value (only before validation) is left out.
    pub fn credentials(&self) -> Vec<(String, Role, String)> {
        self.tokens
            .iter()
            .filter_map(|t| Some((t.name.clone(), t.role, t.secret()?.expose().to_owned())))
            .collect()
    }

    /// Reads each `auth.tokens[i].token_env` from `env`; a missing or empty variable
    /// is an error.
    pub(super) fn resolve_token_env(&mut self, env: &HashMap<String, String>) -> FieldErrors {
        let mut errors = FieldErrors::none();
        for (i, t) in self.tokens.iter_mut().enumerate() {
            let (Some(var), None) = (&t.token_env, &t.token) else {
                continue;
            };
            match env.get(var) {
                Some(v) if !v.is_empty() => t.resolved = Some(Secret::new(v.clone())),
                Some(_) => errors.push(
                    format!("auth.tokens[{i}].token_env"),
                    format!("environment variable {var} is empty"),
                ),
                None => errors.push(
                    format!("auth.tokens[{i}].token_env"),
                    format!("environment variable {var} is not set"),
                ),
            }
        }
        errors
    }

    /// Records every rule `[auth]` breaks (the roles were checked on deserialize).
    pub(super) fn validate(&self, errors: &mut FieldErrors) {
        let mut names = HashMap::new();
        let mut tokens: Vec<(usize, &Secret)> = Vec::new();
        for (i, t) in self.tokens.iter().enumerate() {
            let key = format!("auth.tokens[{i}]");
            if t.name.is_empty() {
                errors.push(format!("{key}.name"), "must not be empty");
            } else if let Some(first) = names.insert(t.name.as_str(), i) {
                errors.push(
                    format!("{key}.name"),
                    format!("duplicate name `{}` (also auth.tokens[{first}])", t.name),
                );
                names.insert(t.name.as_str(), first);
            }
            match (&t.token, &t.token_env) {
                (Some(_), Some(_)) => {
                    errors.push(
                        key.as_str(),
                        "give exactly one of token and token_env, not both",
                    );
                    continue;
                }
                (None, None) => errors.push(
                    key.as_str(),
                    "give exactly one of token (the value) and token_env (a variable holding it)",
                ),
                (None, Some(var)) if var.is_empty() => errors.push(
                    format!("{key}.token_env"),
                    "must name an environment variable",
                ),
                _ => {}
            }
            let field = if t.token.is_some() {
                "token"
            } else {
                "token_env"
            };
            let Some(secret) = t.secret() else { continue };
            let chars = secret.expose().chars().count();
            if chars < MIN_TOKEN_CHARS {
                errors.push(format!("{key}.{field}"), format!("tokens must be at least {MIN_TOKEN_CHARS} characters, got {chars} (make one with `openssl rand -hex 32`)"
                ));
            } else if secret.expose().chars().any(|c| !c.is_ascii_graphic()) {
                errors.push(
                    format!("{key}.{field}"),
                    "tokens are printable ASCII without spaces",
                );
            }
            if let Some((first, _)) = tokens.iter().find(|(_, s)| *s == secret) {
                errors.push(
                    format!("{key}.{field}"),
                    format!("same token as auth.tokens[{first}]; every holder needs their own"),
                );
            } else {
                tokens.push((i, secret));
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::Overrides;
    use crate::config::tests::{errors_of, load};

    const OP: &str = "operator-token-0123456789";

    #[test]
    fn tokens_load_from_the_file_and_the_environment() {
        let toml = format!(
            "[[auth.tokens]]\nname = \"alice\"\nrole = \"operator\"\ntoken = \"{OP}\"\n[[auth.tokens]]\nname = \"dash\"\nrole = \"viewer\"\ntoken_env = \"DASH_TOKEN\"\n"
        );
        let c = load(
            Some(&toml),
            &[("DASH_TOKEN", "viewer-token-0123456789")],
            &Overrides::default(),
        )
        .unwrap();
        assert_eq!(
            c.tokens(),
            vec![
                ("alice".into(), Role::Operator, OP.into()),
                (
                    "dash".into(),
                    Role::Viewer,
                    "viewer-token-0123456789".into()
                ),
            ]
        );
        // Neither Debug nor the --check-config JSON shows a token.
        let shown = format!("{c:?}\n{}", serde_json::to_string(&c).unwrap());
        assert!(
            !shown.contains(OP) && !shown.contains("viewer-token"),
            "{shown}"
        );
        assert!(shown.contains("<redacted>") && shown.contains("DASH_TOKEN"));
        // Roles print as the file spells them.
        let json = serde_json::to_value(&c).unwrap();
        assert_eq!(json["auth"]["tokens"][0]["role"], "operator");
        assert_eq!(json["auth"]["tokens"][1]["role"], "viewer");
    }

    #[test]
    fn token_env_must_name_a_set_non_empty_variable() {
        let toml = "[[auth.tokens]]\nname = \"dash\"\nrole = \"viewer\"\ntoken_env = \"CKCM_DASH_TOKEN\"\n";
        assert_eq!(
            errors_of(toml, &[]),
            ["auth.tokens[0].token_env: environment variable CKCM_DASH_TOKEN is not set"]
        );
        assert_eq!(
            errors_of(toml, &[("CKCM_DASH_TOKEN", "")]),
            ["auth.tokens[0].token_env: environment variable CKCM_DASH_TOKEN is empty"]
        );
        let short = errors_of(toml, &[("CKCM_DASH_TOKEN", "abc")]);
        assert!(
            short[0].starts_with(
                "auth.tokens[0].token_env: tokens must be at least 16 characters, got 3"
            ),
            "{short:?}"
        );
    }

    #[test]
    fn token_rules_are_listed_together_naming_each_entry() {
        let toml = format!(
            "[[auth.tokens]]\nname = \"alice\"\nrole = \"operator\"\ntoken = \"{OP}\"\n\
             [[auth.tokens]]\nname = \"alice\"\nrole = \"root\"\ntoken = \"{OP}\"\n\
             [[auth.tokens]]\nname = \"bob\"\nrole = \"viewer\"\ntoken = \"too-short\"\n\
             [[auth.tokens]]\nname = \"carol\"\nrole = \"viewer\"\n\
             [[auth.tokens]]\nname = \"dave\"\nrole = \"viewer\"\ntoken = \"{OP}-dave\"\ntoken_env = \"X\"\n"
        );
        let errors = errors_of(&toml, &[("X", "operator-token-from-env-x")]);
        let text = errors.join("\n");
        for expected in [
            "auth.tokens[1].name: duplicate name `alice` (also auth.tokens[0])",
            "auth.tokens[1].role: unknown role `root`: expected viewer or operator",
            "auth.tokens[1].token: same token as auth.tokens[0]",
            "auth.tokens[2].token: tokens must be at least 16 characters, got 9",
            "auth.tokens[3]: give exactly one of token (the value) and token_env",
            "auth.tokens[4]: give exactly one of token and token_env, not both",
        ] {
            assert!(
                text.contains(expected),
                "{expected:?} missing from:\n{text}"
            );
        }
        assert_eq!(errors.len(), 6, "{text}");
        assert!(!text.contains(OP) && !text.contains("too-short"), "{text}");
    }

    #[test]
    fn a_bad_role_is_listed_with_the_other_errors() {
        let toml = format!(
            "[server]\nmax_ticks = 0\n\
             [[auth.tokens]]\nname = \"alice\"\nrole = \"Operator\"\ntoken = \"{OP}\"\n\
             [[auth.tokens]]\nname = \"bob\"\nrole = \"admin\"\ntoken = \"{OP}-bob\"\n"
        );
        assert_eq!(
            errors_of(&toml, &[]),
            [
                "auth.tokens[0].role: unknown role `Operator`: expected viewer or operator",
                "auth.tokens[1].role: unknown role `admin`: expected viewer or operator",
                "server.max_ticks: must be ≥ 1, got 0",
            ]
        );
        let role: Role = serde_json::from_str("\"viewer\"").unwrap();
        assert_eq!(role, Role::Viewer);
        let refused = serde_json::from_str::<Role>("\"root\"").unwrap_err();
        assert!(
            refused
                .to_string()
                .starts_with("unknown role `root`: expected viewer or operator"),
            "{refused}"
        );
    }
}
