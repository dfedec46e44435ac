//! Arithmetic expressions in parameter values: `"2*pi*25"`, `"beta"`, `"0.1*M"`,
//! `"1000 psi"`. Names refer to model-level parameters; a trailing unit converts to SI.

use crate::suggest::did_you_mean;
use crate::units::parse_unit;
use std::collections::BTreeMap;

/// Resolved parameter values visible to an expression.
pub type Scope = BTreeMap<String, f64>;

/// Evaluates `text` in `scope`. The error says what was expected and where.
pub fn eval(text: &str, scope: &Scope) -> Result<f64, String> {
    let trimmed = text.trim();
    if let Some((head, tail)) = trimmed.rsplit_once(char::is_whitespace) {
        if let Some(unit) = parse_unit(tail) {
            if !scope.contains_key(tail) {
                return Ok(eval(head, scope)? * unit.factor);
            }
        }
    }
    let mut p = Parser {
        s: trimmed.as_bytes(),
        i: 0,
        scope,
        text: trimmed,
    };
    let v = p.sum()?;
    p.skip_ws();
    if p.i < p.s.len() {
        return Err(p.err("an operator or the end of the expression"));
    }
    Ok(v)
}

/// Names an expression refers to (for dependency checks and the editor).
pub fn names(text: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut cur = String::new();
    let mut prev_digit = false;
    for c in text.chars().chain(std::iter::once(' ')) {
        if c.is_ascii_alphabetic() || c == '_' || (!cur.is_empty() && c.is_ascii_digit()) {
            if cur.is_empty() && prev_digit {
                // exponent marker of a number such as 1e9
                continue;
            }
            cur.push(c);
        } else {
            if !cur.is_empty() && !FUNCS.contains(&cur.as_str()) && cur != "pi" {
                out.push(std::mem::take(&mut cur));
            }
            cur.clear();
            prev_digit = c.is_ascii_digit() || c == '.';
        }
    }
    out
}

const FUNCS: [&str; 11] = [
    "sqrt", "exp", "ln", "log10", "sin", "cos", "tan", "abs", "min", "max", "pow",
];

struct Parser<'a> {
    s: &'a [u8],
    i: usize,
    scope: &'a Scope,
    text: &'a str,
}

impl Parser<'_> {
    fn err(&self, expected: &str) -> String {
        format!(
            "in expression '{}' at column {}: expected {}",
            self.text,
            self.i + 1,
            expected
        )
    }
    fn skip_ws(&mut self) {
        while self.i < self.s.len() && self.s[self.i].is_ascii_whitespace() {
            self.i += 1;
        }
    }
    fn peek(&mut self) -> Option<u8> {
        self.skip_ws();
        self.s.get(self.i).copied()
    }
    fn sum(&mut self) -> Result<f64, String> {
        let mut v = self.product()?;
        while let Some(c) = self.peek() {
            match c {
                b'+' => {
                    self.i += 1;
                    v += self.product()?
                }
                b'-' => {
                    self.i += 1;
                    v -= self.product()?
                }
                _ => break,
            }
        }
        Ok(v)
    }
    fn product(&mut self) -> Result<f64, String> {
        let mut v = self.unary()?;
        while let Some(c) = self.peek() {
            match c {
                b'*' => {
                    self.i += 1;
                    v *= self.unary()?
                }
                b'/' => {
                    self.i += 1;
                    v /= self.unary()?
                }
                _ => break,
            }
        }
        Ok(v)
    }
    fn unary(&mut self) -> Result<f64, String> {
        match self.peek() {
            Some(b'-') => {
                self.i += 1;
                Ok(-self.unary()?)
            }
            Some(b'+') => {
                self.i += 1;
                self.unary()
            }
            _ => self.power(),
        }
    }
    fn power(&mut self) -> Result<f64, String> {
        let base = self.atom()?;
        if self.peek() == Some(b'^') {
            self.i += 1;
            let exp = self.unary()?;
            return Ok(base.powf(exp));
        }
        Ok(base)
    }
    fn atom(&mut self) -> Result<f64, String> {
        match self.peek() {
            Some(b'(') => {
                self.i += 1;
                let v = self.sum()?;
                if self.peek() != Some(b')') {
                    return Err(self.err("')'"));
                }
                self.i += 1;
                Ok(v)
            }
            Some(c) if c.is_ascii_digit() || c == b'.' => self.number(),
            Some(c) if c.is_ascii_alphabetic() || c == b'_' => self.name(),
            _ => Err(self.err("a number, a parameter name or '('")),
        }
    }
    fn number(&mut self) -> Result<f64, String> {
        let start = self.i;
        while self.i < self.s.len() {
            let c = self.s[self.i];
            let exp_sign = (c == b'+' || c == b'-')
                && self.i > start
                && matches!(self.s[self.i - 1], b'e' | b'E');
            if c.is_ascii_digit() || c == b'.' || c == b'e' || c == b'E' || exp_sign {
                self.i += 1;
            } else {
                break;
            }
        }
        let lit = &self.text[start..self.i];
        lit.parse::<f64>().map_err(|_| {
            self.i = start;
            self.err("a valid number")
        })
    }
    fn name(&mut self) -> Result<f64, String> {
        let start = self.i;
        while self.i < self.s.len()
            && (self.s[self.i].is_ascii_alphanumeric() || self.s[self.i] == b'_')
        {
            self.i += 1;
        }
        let name = &self.text[start..self.i];
        if FUNCS.contains(&name) {
            return self.call(name);
        }
        match name {
            "pi" => Ok(std::f64::consts::PI),
            _ => self.scope.get(name).copied().ok_or_else(|| {
                let known: Vec<&str> = self.scope.keys().map(|k| k.as_str()).collect();
                format!(
                    "in expression '{}': unknown parameter '{}'{}",
                    self.text,
                    name,
                    did_you_mean(name, known.iter().copied())
                )
            }),
        }
    }
    fn call(&mut self, f: &str) -> Result<f64, String> {
        if self.peek() != Some(b'(') {
            return Err(self.err(&format!("'(' after {f}")));
        }
        self.i += 1;
        let mut args = vec![self.sum()?];
        while self.peek() == Some(b',') {
            self.i += 1;
            args.push(self.sum()?);
        }
        if self.peek() != Some(b')') {
            return Err(self.err("')'"));
        }
        self.i += 1;
        let want = if matches!(f, "min" | "max" | "pow") {
            2
        } else {
            1
        };
        if args.len() != want {
            return Err(format!(
                "in expression '{}': {f} takes {want} argument(s)",
                self.text
            ));
        }
        let a = args[0];
        Ok(match f {
            "sqrt" => a.sqrt(),
            "exp" => a.exp(),
            "ln" => a.ln(),
            "log10" => a.log10(),
            "sin" => a.sin(),
            "cos" => a.cos(),
            "tan" => a.tan(),
            "abs" => a.abs(),
            "min" => a.min(args[1]),
            "max" => a.max(args[1]),
            _ => a.powf(args[1]),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scope() -> Scope {
        [("beta".to_string(), 1.2e9), ("M".to_string(), 20.0)]
            .into_iter()
            .collect()
    }

    #[test]
    fn evaluates_arithmetic_names_and_units() {
        let s = scope();
        assert_eq!(eval("1.5e3", &s).unwrap(), 1500.0);
        assert!((eval("2*pi*25", &s).unwrap() - 157.07963267948966).abs() < 1e-12);
        assert_eq!(eval("0.1*M", &s).unwrap(), 2.0);
        assert_eq!(eval("-2^2", &s).unwrap(), -4.0);
        assert!((eval("1/(2*pi*40)", &s).unwrap() - 0.003978873577).abs() < 1e-12);
        assert_eq!(eval("sqrt(4e4*M)", &s).unwrap(), (4e4f64 * 20.0).sqrt());
        assert!((eval("1000 psi", &s).unwrap() - 6.894757e6).abs() < 1.0);
        assert_eq!(eval("2 bar", &s).unwrap(), 2e5);
        assert_eq!(eval("1e-5", &s).unwrap(), 1e-5);
    }

    #[test]
    fn errors_say_what_and_where() {
        let s = scope();
        let e = eval("bta*2", &s).unwrap_err();
        assert!(
            e.contains("unknown parameter 'bta'") && e.contains("did you mean 'beta'"),
            "{e}"
        );
        let e = eval("2*(3", &s).unwrap_err();
        assert!(e.contains("expected ')'"), "{e}");
        assert!(eval("", &s).is_err());
        assert!(eval("2 3", &s).is_err());
    }

    #[test]
    fn lists_referenced_names() {
        assert_eq!(names("2*pi*wn + sqrt(beta) - 1e9"), vec!["wn", "beta"]);
    }
}
