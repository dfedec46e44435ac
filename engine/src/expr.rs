//! Arithmetic expressions in parameter values: `"2*pi*25"`, `"beta"`, `"0.1*M"`,
//! `"1000 psi"`. Names refer to model-level parameters; a trailing unit converts to SI.

use crate::suggest::did_you_mean;
use crate::units::parse_unit;
use std::collections::BTreeMap;

/// Resolved parameter values visible to an expression.
pub type Scope = BTreeMap<String, f64>;

/// Evaluates `text` in `scope`. The error says what was expected and where.
pub fn eval(text: &str, scope: &Scope) -> Result<f64, String> {
    Ok(Expr::parse(text, &[], scope)?.eval(&[]))
}

/// A parsed expression: names in `vars` are variables read at each evaluation (a math
/// block's inputs), the others are the scope's values, fixed when parsed.
#[derive(Clone, Debug, PartialEq)]
pub struct Expr(Node);

#[derive(Clone, Debug, PartialEq)]
enum Node {
    Num(f64),
    Var(usize),
    Neg(Box<Node>),
    Bin(Op, Box<Node>, Box<Node>),
    Call(&'static str, Vec<Node>),
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Op {
    Add,
    Sub,
    Mul,
    Div,
    Pow,
}

impl Expr {
    /// Parses `text`, a trailing unit converting the whole to SI (`"1000 psi"`).
    pub fn parse(text: &str, vars: &[&str], scope: &Scope) -> Result<Expr, String> {
        let trimmed = text.trim();
        if let Some((head, tail)) = trimmed.rsplit_once(char::is_whitespace) {
            if let Some(unit) = parse_unit(tail) {
                if !scope.contains_key(tail) && !vars.contains(&tail) {
                    let Expr(head) = Expr::parse(head, vars, scope)?;
                    let factor = Box::new(Node::Num(unit.factor));
                    return Ok(Expr(Node::Bin(Op::Mul, Box::new(head), factor)));
                }
            }
        }
        let mut p = Parser {
            s: trimmed.as_bytes(),
            i: 0,
            scope,
            vars,
            text: trimmed,
        };
        let node = p.sum()?;
        p.skip_ws();
        if p.i < p.s.len() {
            return Err(p.err("an operator or the end of the expression"));
        }
        Ok(Expr(node))
    }

    /// The value with the variables at `vars` (in the order given to [`Expr::parse`]).
    pub fn eval(&self, vars: &[f64]) -> f64 {
        self.0.eval(vars)
    }
}

impl Node {
    fn eval(&self, vars: &[f64]) -> f64 {
        match self {
            Node::Num(v) => *v,
            Node::Var(i) => vars[*i],
            Node::Neg(a) => -a.eval(vars),
            Node::Bin(op, a, b) => {
                let (a, b) = (a.eval(vars), b.eval(vars));
                match op {
                    Op::Add => a + b,
                    Op::Sub => a - b,
                    Op::Mul => a * b,
                    Op::Div => a / b,
                    Op::Pow => a.powf(b),
                }
            }
            Node::Call(f, args) => {
                let a = args[0].eval(vars);
                let b = || args[1].eval(vars);
                match *f {
                    "sqrt" => a.sqrt(),
                    "exp" => a.exp(),
                    "ln" => a.ln(),
                    "log10" => a.log10(),
                    "sin" => a.sin(),
                    "cos" => a.cos(),
                    "tan" => a.tan(),
                    "abs" => a.abs(),
                    "sign" => sign(a),
                    "min" => a.min(b()),
                    "max" => a.max(b()),
                    _ => a.powf(b()),
                }
            }
        }
    }
}

/// -1, 0 or 1 (0 at 0, unlike `f64::signum`).
fn sign(a: f64) -> f64 {
    if a > 0.0 {
        1.0
    } else if a < 0.0 {
        -1.0
    } else {
        0.0
    }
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

const FUNCS: [&str; 12] = [
    "sqrt", "exp", "ln", "log10", "sin", "cos", "tan", "abs", "sign", "min", "max", "pow",
];

struct Parser<'a> {
    s: &'a [u8],
    i: usize,
    scope: &'a Scope,
    vars: &'a [&'a str],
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
    /// Left-associative binary operators of one precedence level over `operand`.
    fn binary(
        &mut self,
        ops: [(u8, Op); 2],
        operand: fn(&mut Self) -> Result<Node, String>,
    ) -> Result<Node, String> {
        let mut v = operand(self)?;
        while let Some(c) = self.peek() {
            let Some(&(_, op)) = ops.iter().find(|(sym, _)| *sym == c) else {
                break;
            };
            self.i += 1;
            v = Node::Bin(op, Box::new(v), Box::new(operand(self)?));
        }
        Ok(v)
    }
    fn sum(&mut self) -> Result<Node, String> {
        self.binary([(b'+', Op::Add), (b'-', Op::Sub)], Self::product)
    }
    fn product(&mut self) -> Result<Node, String> {
        self.binary([(b'*', Op::Mul), (b'/', Op::Div)], Self::unary)
    }
    fn unary(&mut self) -> Result<Node, String> {
        match self.peek() {
            Some(b'-') => {
                self.i += 1;
                Ok(Node::Neg(Box::new(self.unary()?)))
            }
            Some(b'+') => {
                self.i += 1;
                self.unary()
            }
            _ => self.power(),
        }
    }
    fn power(&mut self) -> Result<Node, String> {
        let base = self.atom()?;
        if self.peek() == Some(b'^') {
            self.i += 1;
            let exp = self.unary()?;
            return Ok(Node::Bin(Op::Pow, Box::new(base), Box::new(exp)));
        }
        Ok(base)
    }
    fn atom(&mut self) -> Result<Node, String> {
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
    fn number(&mut self) -> Result<Node, String> {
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
        lit.parse::<f64>().map(Node::Num).map_err(|_| {
            self.i = start;
            self.err("a valid number")
        })
    }
    fn name(&mut self) -> Result<Node, String> {
        let start = self.i;
        while self.i < self.s.len()
            && (self.s[self.i].is_ascii_alphanumeric() || self.s[self.i] == b'_')
        {
            self.i += 1;
        }
        let name = &self.text[start..self.i];
        if let Some(f) = FUNCS.iter().find(|f| **f == name) {
            return self.call(f);
        }
        if let Some(k) = self.vars.iter().position(|v| *v == name) {
            return Ok(Node::Var(k));
        }
        match name {
            "pi" => Ok(Node::Num(std::f64::consts::PI)),
            _ => self.scope.get(name).map(|v| Node::Num(*v)).ok_or_else(|| {
                let known: Vec<&str> = self
                    .vars
                    .iter()
                    .copied()
                    .chain(self.scope.keys().map(|k| k.as_str()))
                    .collect();
                format!(
                    "in expression '{}': unknown parameter '{}'{}",
                    self.text,
                    name,
                    did_you_mean(name, known.iter().copied())
                )
            }),
        }
    }
    fn call(&mut self, f: &'static str) -> Result<Node, String> {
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
        Ok(Node::Call(f, args))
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
    fn variables_are_read_at_each_evaluation() {
        let s = scope();
        let e = Expr::parse("u1 * sqrt(abs(u2)) / M + sign(u2)", &["u1", "u2"], &s).unwrap();
        assert_eq!(e.eval(&[2.0, -16.0]), 2.0 * 4.0 / 20.0 - 1.0);
        assert_eq!(e.eval(&[1.0, 0.0]), 0.0);
        assert_eq!(
            Expr::parse("max(u, 0) 1 bar", &["u"], &s)
                .unwrap()
                .eval(&[3.0]),
            3e5
        );
        let err = Expr::parse("u3", &["u1", "u2"], &s).unwrap_err();
        assert!(err.contains("unknown parameter 'u3'") && err.contains("did you mean 'u1'"));
    }

    #[test]
    fn lists_referenced_names() {
        assert_eq!(names("2*pi*wn + sqrt(beta) - 1e9"), vec!["wn", "beta"]);
    }
}
