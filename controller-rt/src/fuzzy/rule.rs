//! The linguistic rule syntax:
//!
//! ```text
//! rule   := "if" clause ("and" clause)* "then" clause ("with" weight)?
//! clause := variable "is" term | "(" variable "is" term ")"
//! ```
//!
//! Keywords are case-insensitive (the paper prints `If`); variable and term names are
//! identifiers (`[A-Za-z_][A-Za-z0-9_]*`) and case-sensitive. The weight is a number in `(0, 1]`.

/// One `variable is term` clause.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Clause<'a> {
    pub variable: &'a str,
    pub term: &'a str,
}

/// A rule as written, before names are resolved.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct ParsedRule<'a> {
    pub antecedents: Vec<Clause<'a>>,
    pub consequent: Clause<'a>,
    pub weight: f64,
}

fn tokens(text: &str) -> Vec<&str> {
    let mut out = Vec::new();
    for word in text.split_whitespace() {
        let mut rest = word;
        while !rest.is_empty() {
            if let Some(stripped) = rest.strip_prefix('(') {
                out.push("(");
                rest = stripped;
            } else if let Some(pos) = rest.find(['(', ')']) {
                if pos > 0 {
                    out.push(&rest[..pos]);
                    rest = &rest[pos..];
                } else {
                    out.push(")");
                    rest = &rest[1..];
                }
            } else {
                out.push(rest);
                rest = "";
            }
        }
    }
    out
}

fn keyword(token: Option<&&str>, word: &str) -> bool {
    token.is_some_and(|t| t.eq_ignore_ascii_case(word))
}

/// Whether `s` is an identifier `[A-Za-z_][A-Za-z0-9_]*`.
pub(crate) fn is_identifier(s: &str) -> bool {
    let mut chars = s.chars();
    chars.next().is_some_and(|c| c.is_ascii_alphabetic() || c == '_')
        && chars.all(|c| c.is_ascii_alphanumeric() || c == '_')
}

const KEYWORDS: [&str; 7] = ["if", "and", "then", "is", "with", "or", "not"];

fn describe(token: Option<&&str>) -> String {
    match token {
        Some(t) => format!("`{t}`"),
        None => "the end of the rule".into(),
    }
}

struct Cursor<'a> {
    tokens: Vec<&'a str>,
    pos: usize,
}

impl<'a> Cursor<'a> {
    fn peek(&self) -> Option<&&'a str> {
        self.tokens.get(self.pos)
    }

    fn next(&mut self) -> Option<&'a str> {
        let t = self.tokens.get(self.pos).copied();
        self.pos += 1;
        t
    }

    fn identifier(&mut self, what: &str) -> Result<&'a str, String> {
        match self.peek() {
            Some(t) if is_identifier(t) && !KEYWORDS.iter().any(|k| t.eq_ignore_ascii_case(k)) => {
                Ok(self.next().unwrap_or_default())
            }
            other => Err(format!("expected {what}, found {}", describe(other))),
        }
    }

    fn clause(&mut self) -> Result<Clause<'a>, String> {
        let open = self.peek() == Some(&"(");
        if open {
            self.pos += 1;
        }
        let variable = self.identifier("a variable name")?;
        if !keyword(self.peek(), "is") {
            return Err(format!(
                "expected `is` after `{variable}`, found {}",
                describe(self.peek())
            ));
        }
        self.pos += 1;
        if keyword(self.peek(), "not") {
            return Err("`is not` is not supported; name the complementary term instead".into());
        }
        let term = self.identifier(&format!("a term name after `{variable} is`"))?;
        if open {
            if self.peek() != Some(&")") {
                return Err(format!(
                    "expected `)` after `{variable} is {term}`, found {}",
                    describe(self.peek())
                ));
            }
            self.pos += 1;
        }
        Ok(Clause { variable, term })
    }
}

/// Parses one rule; the error says what was expected where.
pub(crate) fn parse_rule(text: &str) -> Result<ParsedRule<'_>, String> {
    let mut c = Cursor {
        tokens: tokens(text),
        pos: 0,
    };
    if !keyword(c.peek(), "if") {
        return Err(format!(
            "expected the rule to start with `if`, found {}",
            describe(c.peek())
        ));
    }
    c.pos += 1;
    let mut antecedents = vec![c.clause()?];
    loop {
        if keyword(c.peek(), "and") {
            c.pos += 1;
            antecedents.push(c.clause()?);
        } else if keyword(c.peek(), "then") {
            c.pos += 1;
            break;
        } else if keyword(c.peek(), "or") {
            return Err("`or` is not supported; write one rule per alternative".into());
        } else {
            return Err(format!("expected `and` or `then`, found {}", describe(c.peek())));
        }
    }
    let consequent = c.clause()?;
    let mut weight = 1.0;
    if keyword(c.peek(), "with") {
        c.pos += 1;
        let token = c.next();
        weight = match token.map(str::parse::<f64>) {
            Some(Ok(w)) if w > 0.0 && w <= 1.0 => w,
            _ => {
                return Err(format!(
                    "expected a weight in (0, 1] after `with`, found {}",
                    describe(token.as_ref())
                ));
            }
        };
    }
    if let Some(t) = c.peek() {
        return Err(format!("unexpected `{t}` after the consequent"));
    }
    Ok(ParsedRule {
        antecedents,
        consequent,
        weight,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_plain_and_parenthesized_forms() {
        let a = parse_rule("if x is a and y is b then z is c").expect("plain");
        let b = parse_rule("If (x is a) and (y is b) then (z is c)").expect("paper form");
        assert_eq!(a, b);
        assert_eq!(a.antecedents.len(), 2);
        assert_eq!(
            a.consequent,
            Clause {
                variable: "z",
                term: "c"
            }
        );
        assert_eq!(a.weight, 1.0);
        let w = parse_rule("IF x IS a THEN z IS c WITH 0.25").expect("weight");
        assert_eq!(w.weight, 0.25);
    }

    #[test]
    fn rejects_malformed_rules() {
        for (text, expected) in [
            ("x is a then z is c", "start with `if`"),
            ("if x a then z is c", "expected `is` after `x`"),
            ("if x is a or y is b then z is c", "`or` is not supported"),
            ("if x is not a then z is c", "`is not`"),
            ("if x is a then z is c with 0", "weight in (0, 1]"),
            ("if x is a then z is c with 1.5", "weight in (0, 1]"),
            ("if x is a then z is c with", "the end of the rule"),
            ("if (x is a then z is c", "expected `)`"),
            ("if x is a then z is c extra", "unexpected `extra`"),
            ("if x is a", "expected `and` or `then`"),
            ("if x is then z is c", "a term name"),
            ("if 1x is a then z is c", "a variable name"),
        ] {
            let err = parse_rule(text).expect_err(text);
            assert!(err.contains(expected), "{text}: {err}");
        }
    }
}
