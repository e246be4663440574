//! The BVH reader's cursor: tokens of the hierarchy, positions for error messages, numbers.
//!
//! [`Cursor`] walks the bytes once, keeping the line and the column of each [`Token`] so that
//! every [`ParseError`] names where the file went wrong and what was expected there.

use super::error::{ParseError, ParseErrorKind};

/// The read position in the bytes, with its line and the start of that line (for columns).
pub(super) struct Cursor<'a> {
    pub(super) s: &'a [u8],
    pub(super) pos: usize,
    pub(super) line: usize,
    pub(super) line_start: usize,
}

/// A token: byte range plus its position.
#[derive(Clone, Copy)]
pub(super) struct Token {
    pub(super) start: usize,
    pub(super) end: usize,
    pub(super) line: usize,
    pub(super) column: usize,
}

/// Spaces within a line: blank, tab, vertical tab, form feed (not line breaks).
pub(super) fn is_space(b: u8) -> bool {
    matches!(b, b' ' | b'\t' | 0x0b | 0x0c)
}

impl<'a> Cursor<'a> {
    /// A cursor at the start of `s`, past a UTF-8 byte order mark if there is one.
    pub(super) fn new(s: &'a [u8]) -> Self {
        // Skip a UTF-8 byte order mark.
        let pos = if s.starts_with(&[0xEF, 0xBB, 0xBF]) {
            3
        } else {
            0
        };
        Cursor {
            s,
            pos,
            line: 1,
            line_start: 0,
        }
    }

    /// The 1-based column of the cursor on its line.
    pub(super) fn column(&self) -> usize {
        self.pos - self.line_start + 1
    }

    /// An error of `kind` at the cursor.
    pub(super) fn error_here(&self, kind: ParseErrorKind) -> ParseError {
        ParseError {
            line: self.line,
            column: self.column(),
            kind,
        }
    }

    /// Consumes one line break (`\n`, `\r\n` or a lone `\r`) at the cursor, if any.
    pub(super) fn eat_newline(&mut self) -> bool {
        match self.s.get(self.pos) {
            Some(b'\n') => self.pos += 1,
            Some(b'\r') => {
                self.pos += 1;
                if self.s.get(self.pos) == Some(&b'\n') {
                    self.pos += 1;
                }
            }
            _ => return false,
        }
        self.line += 1;
        self.line_start = self.pos;
        true
    }

    /// Skips spaces, stopping at a line break.
    pub(super) fn skip_spaces(&mut self) {
        while self.pos < self.s.len() && is_space(self.s[self.pos]) {
            self.pos += 1;
        }
    }

    /// Skips spaces and line breaks.
    pub(super) fn skip_whitespace(&mut self) {
        loop {
            self.skip_spaces();
            if !self.eat_newline() {
                break;
            }
        }
    }

    /// Next whitespace-delimited token; `{` and `}` at a token start are tokens of their own.
    pub(super) fn next_token(&mut self) -> Option<Token> {
        self.skip_whitespace();
        if self.pos >= self.s.len() {
            return None;
        }
        let start = self.pos;
        let column = self.column();
        if matches!(self.s[start], b'{' | b'}') {
            self.pos += 1;
        } else {
            while self.pos < self.s.len()
                && !is_space(self.s[self.pos])
                && !matches!(self.s[self.pos], b'\n' | b'\r' | b'{' | b'}')
            {
                self.pos += 1;
            }
        }
        Some(Token {
            start,
            end: self.pos,
            line: self.line,
            column,
        })
    }

    /// The rest of the current line, trimmed (used for names, which may contain spaces).
    pub(super) fn rest_of_line(&mut self) -> Token {
        self.skip_spaces();
        let start = self.pos;
        let column = self.column();
        while self.pos < self.s.len() && !matches!(self.s[self.pos], b'\n' | b'\r') {
            self.pos += 1;
        }
        let mut end = self.pos;
        while end > start && is_space(self.s[end - 1]) {
            end -= 1;
        }
        Token {
            start,
            end,
            line: self.line,
            column,
        }
    }

    /// The token's text (`<invalid UTF-8>` when it is not UTF-8).
    pub(super) fn text(&self, t: Token) -> &'a str {
        std::str::from_utf8(&self.s[t.start..t.end]).unwrap_or("<invalid UTF-8>")
    }

    /// The token's text with invalid UTF-8 replaced (for error messages).
    pub(super) fn lossy(&self, t: Token) -> String {
        String::from_utf8_lossy(&self.s[t.start..t.end]).into_owned()
    }

    /// Whether the token is `keyword`, ignoring ASCII case.
    pub(super) fn is(&self, t: Token, keyword: &str) -> bool {
        self.s[t.start..t.end].eq_ignore_ascii_case(keyword.as_bytes())
    }

    /// "Expected `expected`" at the end of the file.
    pub(super) fn eof_error(&self, expected: &str) -> ParseError {
        self.error_here(ParseErrorKind::UnexpectedEof {
            expected: expected.to_string(),
        })
    }

    /// "Expected `expected`, found this token" at the token.
    pub(super) fn unexpected(&self, t: Token, expected: &str) -> ParseError {
        at(
            t,
            ParseErrorKind::UnexpectedToken {
                expected: expected.to_string(),
                found: truncate(&self.lossy(t)),
            },
        )
    }

    /// The next token, or the end-of-file error naming `expected`.
    pub(super) fn expect_token(&mut self, expected: &str) -> Result<Token, ParseError> {
        self.next_token().ok_or_else(|| self.eof_error(expected))
    }

    /// The next token if it is `keyword`, else an error naming it.
    pub(super) fn expect_keyword(&mut self, keyword: &str) -> Result<Token, ParseError> {
        let t = self.expect_token(&format!("`{keyword}`"))?;
        if self.is(t, keyword) {
            Ok(t)
        } else {
            Err(self.unexpected(t, &format!("`{keyword}`")))
        }
    }

    /// The token as a finite number, or an error naming what was `expected`.
    pub(super) fn number(&self, t: Token, expected: &str) -> Result<f64, ParseError> {
        parse_f64(&self.s[t.start..t.end])
            .ok_or_else(|| {
                at(
                    t,
                    ParseErrorKind::InvalidNumber {
                        text: truncate(&self.lossy(t)),
                        expected: expected.to_string(),
                    },
                )
            })
            .and_then(|v| {
                if v.is_finite() {
                    Ok(v)
                } else {
                    Err(at(
                        t,
                        ParseErrorKind::NonFinite {
                            text: truncate(&self.lossy(t)),
                            expected: expected.to_string(),
                        },
                    ))
                }
            })
    }

    /// The next token as a number.
    pub(super) fn expect_number(&mut self, expected: &str) -> Result<f64, ParseError> {
        let t = self.expect_token(expected)?;
        self.number(t, expected)
    }

    /// The token as a non-negative integer count.
    pub(super) fn count(&self, t: Token, expected: &str) -> Result<usize, ParseError> {
        self.text(t).parse::<usize>().map_err(|_| {
            at(
                t,
                ParseErrorKind::InvalidNumber {
                    text: truncate(&self.lossy(t)),
                    expected: expected.to_string(),
                },
            )
        })
    }
}

/// An error of `kind` at the token.
pub(super) fn at(t: Token, kind: ParseErrorKind) -> ParseError {
    ParseError {
        line: t.line,
        column: t.column,
        kind,
    }
}

/// At most 40 characters of `s` (an ellipsis marks a cut), for quoting input in errors.
pub(super) fn truncate(s: &str) -> String {
    const MAX: usize = 40;
    if s.chars().count() > MAX {
        let cut: String = s.chars().take(MAX).collect();
        format!("{cut}…")
    } else {
        s.to_string()
    }
}

/// A float of the whole byte slice, or `None`.
fn parse_f64(bytes: &[u8]) -> Option<f64> {
    fast_float2::parse::<f64, _>(bytes).ok()
}

/// What ends a token: spaces and line breaks.
pub(super) fn is_delimiter(b: u8) -> bool {
    is_space(b) || b == b'\n' || b == b'\r'
}

/// The whitespace-delimited token starting at the cursor (for error messages).
pub(super) fn token_at(c: &Cursor<'_>) -> Token {
    let start = c.pos;
    let mut end = start;
    while end < c.s.len() && !is_delimiter(c.s[end]) {
        end += 1;
    }
    Token {
        start,
        end,
        line: c.line,
        column: c.column(),
    }
}
