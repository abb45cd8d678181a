//! "1 pin", "2 pins": counts in labels, with the noun in the number it needs.

/// `n` and `noun`, plural (an added "s") unless `n` is 1.
pub fn counted(n: usize, noun: &str) -> String {
    if n == 1 {
        format!("1 {noun}")
    } else {
        format!("{n} {noun}s")
    }
}

#[cfg(test)]
mod tests {
    use super::counted;

    #[test]
    fn one_is_singular_the_rest_plural() {
        assert_eq!(counted(0, "pin"), "0 pins");
        assert_eq!(counted(1, "pin"), "1 pin");
        assert_eq!(counted(2, "scribble"), "2 scribbles");
    }
}
