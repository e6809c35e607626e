//! Field errors, the one shape every layer reports a bad value in: the laws' parameter
//! checks, the plant and trajectory configuration, the engine's setup, the daemon's
//! configuration and the API's request conversions. Each layer names fields relative to
//! what it checks; the caller prefixes its own field on the way up ([`FieldErrors::at`]),
//! so `p2` of the NFTSMC gains becomes `spec.gains.syn_tde_nftsmc.p2` without the check
//! knowing where it sits.

use std::fmt;

/// One violated rule: which field, and what the rule is.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{field}: {rule}")]
pub struct FieldError {
    /// The field's path (`k1[0]`, `p2`, `period_s`, `trajectory.radius_m`, …); empty for
    /// the value being checked itself.
    pub field: String,
    /// The rule it breaks, with the offending value.
    pub rule: String,
}

impl FieldError {
    /// `rule` broken by `field`.
    pub fn new(field: impl Into<String>, rule: impl Into<String>) -> Self {
        FieldError {
            field: field.into(),
            rule: rule.into(),
        }
    }

    /// The same rule with the field a child of `parent`: `phi` at `switching` is
    /// `switching.phi`, `[1]` at `noise_std_n` is `noise_std_n[1]`, and the value itself
    /// (an empty field) is `parent`.
    pub fn at(mut self, parent: &str) -> Self {
        self.field = if self.field.is_empty() {
            parent.to_owned()
        } else if parent.is_empty() {
            self.field
        } else if self.field.starts_with('[') {
            format!("{parent}{}", self.field)
        } else {
            format!("{parent}.{}", self.field)
        };
        self
    }
}

/// Every rule a value breaks, each with the path of its field; rendered `key: rule`,
/// joined by `; `. A value of this type returned as an error is never empty (the
/// constructors that return `Result` see to it).
#[derive(Clone, Debug, Default, PartialEq, Eq, thiserror::Error)]
pub struct FieldErrors(Vec<FieldError>);

impl FieldErrors {
    /// No errors yet: collect with [`push`](Self::push), finish with
    /// [`into_result`](Self::into_result).
    pub fn none() -> Self {
        FieldErrors(Vec::new())
    }

    /// The one error `rule` broken by `field` (empty: the value being checked itself).
    pub fn new(field: impl Into<String>, rule: impl Into<String>) -> Self {
        FieldErrors(vec![FieldError::new(field, rule)])
    }

    /// Every (field, rule) of `violations`, or `Ok` when there is none.
    pub fn all(violations: impl IntoIterator<Item = (String, String)>) -> Result<(), Self> {
        violations
            .into_iter()
            .map(|(field, rule)| FieldError { field, rule })
            .collect::<FieldErrors>()
            .into_result()
    }

    /// Adds `rule` broken by `field`.
    pub fn push(&mut self, field: impl Into<String>, rule: impl Into<String>) {
        self.0.push(FieldError::new(field, rule));
    }

    /// Adds every error of `other`.
    pub fn append(&mut self, other: FieldErrors) {
        self.0.extend(other.0);
    }

    /// `Ok` when there is no error, else these errors.
    pub fn into_result(self) -> Result<(), Self> {
        if self.0.is_empty() { Ok(()) } else { Err(self) }
    }

    /// The same rules, with each field a child of `parent` (see [`FieldError::at`]).
    pub fn at(self, parent: &str) -> Self {
        FieldErrors(self.0.into_iter().map(|e| e.at(parent)).collect())
    }

    /// Whether some error names exactly `field`.
    pub fn names(&self, field: &str) -> bool {
        self.0.iter().any(|e| e.field == field)
    }

    /// Whether there is no error.
    pub fn is_empty(&self) -> bool {
        self.0.is_empty()
    }

    /// How many errors.
    pub fn len(&self) -> usize {
        self.0.len()
    }

    /// Each error, in the order found.
    pub fn iter(&self) -> std::slice::Iter<'_, FieldError> {
        self.0.iter()
    }
}

impl fmt::Display for FieldErrors {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (i, e) in self.0.iter().enumerate() {
            if i > 0 {
                f.write_str("; ")?;
            }
            write!(f, "{e}")?;
        }
        Ok(())
    }
}

impl std::ops::Index<usize> for FieldErrors {
    type Output = FieldError;

    fn index(&self, i: usize) -> &FieldError {
        &self.0[i]
    }
}

impl From<FieldError> for FieldErrors {
    fn from(e: FieldError) -> Self {
        FieldErrors(vec![e])
    }
}

impl FromIterator<FieldError> for FieldErrors {
    fn from_iter<I: IntoIterator<Item = FieldError>>(iter: I) -> Self {
        FieldErrors(iter.into_iter().collect())
    }
}

impl Extend<FieldError> for FieldErrors {
    fn extend<I: IntoIterator<Item = FieldError>>(&mut self, iter: I) {
        self.0.extend(iter);
    }
}

impl IntoIterator for FieldErrors {
    type Item = FieldError;
    type IntoIter = std::vec::IntoIter<FieldError>;

    fn into_iter(self) -> Self::IntoIter {
        self.0.into_iter()
    }
}

impl<'a> IntoIterator for &'a FieldErrors {
    type Item = &'a FieldError;
    type IntoIter = std::slice::Iter<'a, FieldError>;

    fn into_iter(self) -> Self::IntoIter {
        self.0.iter()
    }
}

/// [`FieldErrors::at`] on a check's result.
pub trait AtField<T> {
    /// The error's fields as children of `parent`.
    fn at(self, parent: &str) -> Result<T, FieldErrors>;
}

impl<T> AtField<T> for Result<T, FieldErrors> {
    fn at(self, parent: &str) -> Result<T, FieldErrors> {
        self.map_err(|e| e.at(parent))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fields_are_prefixed_on_the_way_up() {
        let e = FieldErrors::all([
            ("phi".to_owned(), "must be finite".to_owned()),
            ("[1]".to_owned(), "must be finite".to_owned()),
            (String::new(), "is required".to_owned()),
        ])
        .unwrap_err()
        .at("switching")
        .at("spec");
        assert_eq!(
            e.to_string(),
            "spec.switching.phi: must be finite; spec.switching[1]: must be finite; spec.switching: is required"
        );
        assert_eq!(e.len(), 3);
        assert!(e.names("spec.switching[1]"));
        assert!(!e.names("switching[1]"));
    }

    #[test]
    fn an_empty_parent_leaves_the_fields_as_they_are() {
        let e = FieldErrors::new("k1[0]", "must be finite and > 0, got 0").at("");
        assert_eq!(e.to_string(), "k1[0]: must be finite and > 0, got 0");
    }

    #[test]
    fn no_error_is_ok_and_collected_errors_keep_their_order() {
        assert!(FieldErrors::all(Vec::new()).is_ok());
        assert_eq!(FieldErrors::none().into_result(), Ok(()));
        let mut errors = FieldErrors::none();
        errors.push("b", "second rule");
        errors.append(FieldErrors::new("a", "first rule"));
        let e = errors.into_result().unwrap_err();
        assert_eq!(e.to_string(), "b: second rule; a: first rule");
        let fields: Vec<&str> = e.iter().map(|e| e.field.as_str()).collect();
        assert_eq!(fields, ["b", "a"]);
    }

    #[test]
    fn a_result_is_prefixed_through_at_field() {
        let r: Result<(), FieldErrors> = Err(FieldErrors::new("", "is required"));
        assert_eq!(
            r.at("trajectory").unwrap_err().to_string(),
            "trajectory: is required"
        );
    }
}
