//! Number formatting for tables people compare against printed references.

/// `x` with `digits` significant digits in fixed notation (as the book prints its tables).
pub fn sig(x: f64, digits: usize) -> String {
    if x == 0.0 || !x.is_finite() {
        return format!("{x}");
    }
    let int_digits = x.abs().log10().floor() as i64 + 1;
    let decimals = (digits as i64 - int_digits).max(0) as usize;
    format!("{x:.decimals$}")
}

#[cfg(test)]
mod tests {
    use super::sig;

    #[test]
    fn significant_digits() {
        assert_eq!(sig(-75.237_241, 7), "-75.23724");
        assert_eq!(sig(-0.881_349_1, 7), "-0.8813491");
        assert_eq!(sig(342.443_9, 7), "342.4439");
        assert_eq!(sig(0.0, 7), "0");
        assert_eq!(sig(12345678.0, 7), "12345678");
    }
}
