//! One error shape for user input: `FieldError { key, message }`. Each nested validator reports
//! the key relative to its own table and the caller prefixes its path (`within`, `at`), so that
//! every error names its full dotted key, with array indices (`disturbance.wind[1].peak_mps`).

/// A value a user wrote that cannot be used, with its full dotted key and what to do.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("`{key}`: {message}")]
pub struct FieldError {
    /// Dotted path from the root of the document (`controller.gains.k_z`, `disturbance.wind[1]`).
    pub key: String,
    /// What is wrong and what would be right.
    pub message: String,
}

impl FieldError {
    /// An error at `key` (relative to the validator's table).
    pub fn new(key: impl Into<String>, message: impl Into<String>) -> Self {
        Self { key: key.into(), message: message.into() }
    }

    /// The same error seen from the enclosing table `table`: `k_z` becomes `gains.k_z`.
    pub fn within(mut self, table: &str) -> Self {
        self.key = join(table, &self.key);
        self
    }

    /// The same error seen from the array `table` at `index`: `peak_mps` becomes `wind[1].peak_mps`.
    pub fn at(self, table: &str, index: usize) -> Self {
        self.within(&format!("{table}[{index}]"))
    }
}

fn join(table: &str, key: &str) -> String {
    match (table.is_empty(), key.is_empty()) {
        (true, _) => key.to_string(),
        (false, true) => table.to_string(),
        (false, false) if key.starts_with('[') => format!("{table}{key}"),
        _ => format!("{table}.{key}"),
    }
}

/// Prefixing on results.
pub trait Within<T> {
    /// Prefixes the error's key with the enclosing table, as [`FieldError::within`].
    fn within(self, table: &str) -> Result<T, FieldError>;
    /// Prefixes the error's key with the array entry, as [`FieldError::at`].
    fn at(self, table: &str, index: usize) -> Result<T, FieldError>;
}

impl<T> Within<T> for Result<T, FieldError> {
    fn within(self, table: &str) -> Result<T, FieldError> {
        self.map_err(|e| e.within(table))
    }
    fn at(self, table: &str, index: usize) -> Result<T, FieldError> {
        self.map_err(|e| e.at(table, index))
    }
}

/// `v` finite.
pub fn finite(key: &str, v: f64) -> Result<(), FieldError> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(FieldError::new(key, format!("{v} must be a finite number")))
    }
}

/// `v` finite and > 0.
pub fn positive(key: &str, v: f64) -> Result<(), FieldError> {
    finite(key, v)?;
    if v > 0.0 {
        Ok(())
    } else {
        Err(FieldError::new(key, format!("{v} must be positive")))
    }
}

/// `v` finite and >= 0.
pub fn non_negative(key: &str, v: f64) -> Result<(), FieldError> {
    finite(key, v)?;
    if v >= 0.0 {
        Ok(())
    } else {
        Err(FieldError::new(key, format!("{v} must be >= 0")))
    }
}

/// Every entry finite and > 0; the key of a bad one carries its index (`kp_pos[1]`).
pub fn positive_each(key: &str, v: &[f64]) -> Result<(), FieldError> {
    v.iter().enumerate().try_for_each(|(i, x)| positive(&format!("{key}[{i}]"), *x))
}

/// Every entry finite, as `positive_each`.
pub fn finite_each(key: &str, v: &[f64]) -> Result<(), FieldError> {
    v.iter().enumerate().try_for_each(|(i, x)| finite(&format!("{key}[{i}]"), *x))
}

/// Every entry finite and >= 0, as `positive_each`.
pub fn non_negative_each(key: &str, v: &[f64]) -> Result<(), FieldError> {
    v.iter().enumerate().try_for_each(|(i, x)| non_negative(&format!("{key}[{i}]"), *x))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn prefixes_build_full_dotted_keys() {
        let e = FieldError::new("peak_mps", "bad").at("wind", 1).within("disturbance");
        assert_eq!(e.key, "disturbance.wind[1].peak_mps");
        let e = FieldError::new("", "bad").within("controller");
        assert_eq!(e.key, "controller");
        let e = FieldError::new("[2]", "bad").within("boundary").within("switching");
        assert_eq!(e.key, "switching.boundary[2]");
        assert_eq!(e.to_string(), "`switching.boundary[2]`: bad");
    }
}
