//! The BVH reader: one pass over the bytes, no token vector, no recursion.
//!
//! The hierarchy is read token by token (names are the rest of their line, so they may contain
//! spaces or colons); the MOTION section is read line by line with a fast float parser straight
//! into one frame-major `Vec<f64>`. Tokens, positions and numbers come from `cursor.rs`.

use super::cursor::{Cursor, Token, at, is_delimiter, is_space, token_at, truncate};
use super::error::{ParseError, ParseErrorKind};
use super::{Bvh, BvhNode, Channel, NodeKind};

/// What to do when `Frames:` disagrees with the number of frame lines present.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum FrameCountPolicy {
    /// Fewer lines than declared is [`ParseErrorKind::TooFewFrames`] (a truncated file); more
    /// is [`ParseErrorKind::TooManyFrames`]. Blank lines are ignored either way.
    #[default]
    Strict,
    /// Keep whatever complete frame lines are present, ignoring the declared count.
    TrustLines,
}

/// Reader settings.
#[derive(Clone, Debug)]
pub struct ParseOptions {
    pub frame_count: FrameCountPolicy,
    /// Deepest allowed nesting of `{ }` blocks (protects against hostile input).
    pub max_depth: usize,
}

impl Default for ParseOptions {
    fn default() -> Self {
        ParseOptions {
            frame_count: FrameCountPolicy::Strict,
            max_depth: 512,
        }
    }
}

/// An open `{` block.
struct Open {
    node: usize,
    brace: Token,
}

pub(super) fn parse(bytes: &[u8], options: &ParseOptions) -> Result<Bvh, ParseError> {
    let mut c = Cursor::new(bytes);
    let first = c.next_token().ok_or(ParseError {
        line: 1,
        column: 1,
        kind: ParseErrorKind::Empty,
    })?;
    if !c.is(first, "HIERARCHY") {
        return Err(c.unexpected(first, "`HIERARCHY`"));
    }
    let mut h = Hierarchy::default();
    loop {
        let Some(t) = c.next_token() else {
            return Err(match h.stack.last() {
                Some(open) => at(open.brace, ParseErrorKind::UnclosedBrace),
                None if h.nodes.is_empty() => c.eof_error("`ROOT`"),
                None => c.error_here(ParseErrorKind::MissingMotion),
            });
        };
        if c.is(t, "ROOT") || c.is(t, "JOINT") {
            h.read_joint(&mut c, t, options)?;
        } else if c.is(t, "End") {
            h.read_end_site(&mut c, t, options)?;
        } else if c.is(t, "OFFSET") {
            let p = h.open_node(&c, t)?;
            for k in 0..3 {
                h.nodes[p].offset[k] = c.expect_number("an OFFSET coordinate")?;
            }
        } else if c.is(t, "CHANNELS") {
            h.read_channels(&mut c, t)?;
        } else if c.is(t, "}") {
            if h.stack.pop().is_none() {
                return Err(at(t, ParseErrorKind::UnmatchedCloseBrace));
            }
        } else if c.is(t, "MOTION") {
            if let Some(open) = h.stack.last() {
                return Err(at(open.brace, ParseErrorKind::UnclosedBrace));
            }
            if h.nodes.is_empty() {
                return Err(at(t, ParseErrorKind::NoRoot));
            }
            break;
        } else {
            let expected = match h.current() {
                None => "`ROOT` or `MOTION`",
                Some(p) if h.nodes[p].kind == NodeKind::EndSite => "`OFFSET` or `}`",
                Some(_) => "`JOINT`, `End Site`, `OFFSET`, `CHANNELS` or `}`",
            };
            return Err(c.unexpected(t, expected));
        }
    }

    let declared = read_frames_header(&mut c)?;
    let frame_time = read_frame_time(&mut c)?;
    let (values, frames) = read_motion(&mut c, h.num_channels, declared, options.frame_count)?;
    Ok(Bvh {
        nodes: h.nodes,
        frame_time,
        num_channels: h.num_channels,
        frames,
        values,
    })
}

/// The hierarchy read so far: its nodes, the channels they declare and the braces open.
#[derive(Default)]
struct Hierarchy {
    nodes: Vec<BvhNode>,
    num_channels: usize,
    stack: Vec<Open>,
}

impl Hierarchy {
    /// The node whose braces the cursor is in.
    fn current(&self) -> Option<usize> {
        self.stack.last().map(|o| o.node)
    }

    /// The node keyword `t` belongs to: an error outside every node.
    fn open_node(&self, c: &Cursor<'_>, t: Token) -> Result<usize, ParseError> {
        self.current()
            .ok_or_else(|| c.unexpected(t, "`ROOT` or `MOTION`"))
    }

    /// The node keyword `t` belongs to, which must not be an End Site.
    fn open_joint(&self, c: &Cursor<'_>, t: Token) -> Result<usize, ParseError> {
        let p = self.open_node(c, t)?;
        if self.nodes[p].kind == NodeKind::EndSite {
            return Err(c.unexpected(t, "`OFFSET` or `}` inside an End Site"));
        }
        Ok(p)
    }

    /// `ROOT name {` or `JOINT name {` (the brace on the name's line or the next).
    fn read_joint(
        &mut self,
        c: &mut Cursor<'_>,
        t: Token,
        options: &ParseOptions,
    ) -> Result<(), ParseError> {
        let is_root = c.is(t, "ROOT");
        let current = self.current();
        if is_root && current.is_some() {
            return Err(c.unexpected(t, "`JOINT`, `End Site`, `OFFSET`, `CHANNELS` or `}`"));
        }
        if !is_root {
            self.open_joint(c, t)?;
        }
        let name_tok = c.rest_of_line();
        let mut name = c.lossy(name_tok);
        let mut brace_on_line = None;
        if let Some(stripped) = name.strip_suffix('{') {
            brace_on_line = Some(Token {
                start: name_tok.end - 1,
                end: name_tok.end,
                line: name_tok.line,
                column: name_tok.column + name.len() - 1,
            });
            name = stripped.trim_end().to_string();
        }
        if name.is_empty() {
            return Err(at(
                name_tok,
                ParseErrorKind::MissingName { name: c.lossy(t) },
            ));
        }
        // A brace left in the name would be written back as the node's own brace.
        if name.contains(['{', '}']) {
            return Err(at(
                name_tok,
                ParseErrorKind::BraceInName {
                    name: truncate(&name),
                },
            ));
        }
        let brace = match brace_on_line {
            Some(b) => b,
            None => open_brace(c)?,
        };
        let kind = if is_root {
            NodeKind::Root
        } else {
            NodeKind::Joint
        };
        self.push(options, name, kind, current, t, brace)
    }

    /// `End Site {`.
    fn read_end_site(
        &mut self,
        c: &mut Cursor<'_>,
        t: Token,
        options: &ParseOptions,
    ) -> Result<(), ParseError> {
        let p = self.open_joint(c, t)?;
        c.expect_keyword("Site")?;
        let brace = open_brace(c)?;
        let name = format!("{} End", self.nodes[p].name);
        self.push(options, name, NodeKind::EndSite, Some(p), t, brace)
    }

    /// `CHANNELS n name…`: once per joint, before its children.
    fn read_channels(&mut self, c: &mut Cursor<'_>, t: Token) -> Result<(), ParseError> {
        let p = self.open_joint(c, t)?;
        let count_tok = c.expect_token("a channel count")?;
        let declared = c.count(count_tok, "a channel count")?;
        let mut channels = Vec::with_capacity(declared.min(6));
        for found in 0..declared {
            let ct = c.expect_token("a channel name")?;
            match Channel::from_name(c.text(ct)) {
                Some(ch) => channels.push(ch),
                None if is_structural(c, ct) => {
                    return Err(at(
                        ct,
                        ParseErrorKind::ChannelCountMismatch { declared, found },
                    ));
                }
                None => {
                    return Err(at(
                        ct,
                        ParseErrorKind::UnknownChannel {
                            name: truncate(&c.lossy(ct)),
                        },
                    ));
                }
            }
        }
        // A second CHANNELS line on one joint replaces the first.
        let old = std::mem::replace(&mut self.nodes[p].channels, channels);
        if !old.is_empty() || self.nodes[p].first_channel != self.num_channels {
            return Err(c.unexpected(t, "one CHANNELS line per joint, before its children"));
        }
        self.num_channels += self.nodes[p].channels.len();
        Ok(())
    }

    /// Opens a new node at `brace` (no deeper than `options.max_depth`).
    fn push(
        &mut self,
        options: &ParseOptions,
        name: String,
        kind: NodeKind,
        parent: Option<usize>,
        keyword: Token,
        brace: Token,
    ) -> Result<(), ParseError> {
        if self.stack.len() >= options.max_depth {
            return Err(at(
                brace,
                ParseErrorKind::TooDeep {
                    limit: options.max_depth,
                },
            ));
        }
        self.stack.push(Open {
            node: self.nodes.len(),
            brace,
        });
        self.nodes.push(BvhNode {
            name,
            kind,
            parent,
            offset: [0.0; 3],
            channels: Vec::new(),
            first_channel: self.num_channels,
            line: keyword.line,
        });
        Ok(())
    }
}

fn is_structural(c: &Cursor<'_>, t: Token) -> bool {
    [
        "JOINT", "End", "OFFSET", "CHANNELS", "}", "{", "MOTION", "ROOT",
    ]
    .iter()
    .any(|k| c.is(t, k))
}

fn open_brace(c: &mut Cursor<'_>) -> Result<Token, ParseError> {
    let b = c.expect_token("`{`")?;
    if c.is(b, "{") {
        Ok(b)
    } else {
        Err(c.unexpected(b, "`{`"))
    }
}

/// `Frames: n`, also `Frames:n`, `Frames :n` and `Frames:<TAB>n`, any keyword case.
fn read_frames_header(c: &mut Cursor<'_>) -> Result<usize, ParseError> {
    let t = c.expect_token("`Frames:`")?;
    let text = c.text(t);
    let lower = text.to_ascii_lowercase();
    let number_tok = if lower == "frames:" {
        c.expect_token("a frame count")?
    } else if lower == "frames" {
        let colon = c.expect_token("`:`")?;
        if c.is(colon, ":") {
            c.expect_token("a frame count")?
        } else if c.text(colon).starts_with(':') {
            Token {
                start: colon.start + 1,
                column: colon.column + 1,
                ..colon
            }
        } else {
            return Err(c.unexpected(colon, "`:`"));
        }
    } else if lower.starts_with("frames:") {
        Token {
            start: t.start + 7,
            column: t.column + 7,
            ..t
        }
    } else {
        return Err(c.unexpected(t, "`Frames:`"));
    };
    c.count(number_tok, "a frame count")
}

/// `Frame Time: t` (t finite and ≥ 0).
fn read_frame_time(c: &mut Cursor<'_>) -> Result<f64, ParseError> {
    c.expect_keyword("Frame")?;
    let t = c.expect_token("`Time:`")?;
    let lower = c.text(t).to_ascii_lowercase();
    let number_tok = if lower == "time:" {
        c.expect_token("a frame time")?
    } else if lower == "time" {
        let colon = c.expect_token("`:`")?;
        if c.is(colon, ":") {
            c.expect_token("a frame time")?
        } else {
            return Err(c.unexpected(colon, "`:`"));
        }
    } else if lower.starts_with("time:") {
        Token {
            start: t.start + 5,
            column: t.column + 5,
            ..t
        }
    } else {
        return Err(c.unexpected(t, "`Time:`"));
    };
    let value = c.number(number_tok, "a frame time in seconds")?;
    if value < 0.0 {
        return Err(at(
            number_tok,
            ParseErrorKind::InvalidNumber {
                text: c.lossy(number_tok),
                expected: "a frame time ≥ 0".into(),
            },
        ));
    }
    // Nothing else may follow on this line.
    c.skip_spaces();
    if c.pos < c.s.len() && !matches!(c.s[c.pos], b'\n' | b'\r') {
        let rest = c.rest_of_line();
        return Err(c.unexpected(rest, "end of line after the frame time"));
    }
    Ok(value)
}

/// The hot loop: every non-blank line is one frame of exactly `nch` numbers.
fn read_motion(
    c: &mut Cursor<'_>,
    nch: usize,
    declared: usize,
    policy: FrameCountPolicy,
) -> Result<(Vec<f64>, usize), ParseError> {
    let s = c.s;
    let n = s.len();
    let remaining = n.saturating_sub(c.pos);
    // Never trust `Frames:` for the allocation: a value takes at least two bytes.
    let capacity = declared.saturating_mul(nch).min(remaining / 2 + 1);
    let mut values: Vec<f64> = Vec::with_capacity(capacity);
    let mut frames = 0usize;
    c.eat_newline();
    while c.pos < n {
        let mut k = 0usize;
        let line_values_start = values.len();
        loop {
            let mut i = c.pos;
            while i < n && is_space(s[i]) {
                i += 1;
            }
            c.pos = i;
            if i >= n || s[i] == b'\n' || s[i] == b'\r' {
                break;
            }
            let (v, len) = match fast_float2::parse_partial::<f64, _>(&s[i..]) {
                Ok((v, len)) if len > 0 && (i + len >= n || is_delimiter(s[i + len])) => (v, len),
                _ => {
                    let t = token_at(c);
                    return Err(at(
                        t,
                        ParseErrorKind::InvalidNumber {
                            text: truncate(&c.lossy(t)),
                            expected: "a channel value".into(),
                        },
                    ));
                }
            };
            if !v.is_finite() {
                let t = token_at(c);
                return Err(at(
                    t,
                    ParseErrorKind::NonFinite {
                        text: truncate(&c.lossy(t)),
                        expected: "a channel value".into(),
                    },
                ));
            }
            if k < nch {
                values.push(v);
            }
            k += 1;
            c.pos = i + len;
        }
        if k > 0 {
            if frames == declared && policy == FrameCountPolicy::Strict {
                return Err(ParseError {
                    line: c.line,
                    column: 1,
                    kind: ParseErrorKind::TooManyFrames { declared },
                });
            }
            if k != nch {
                values.truncate(line_values_start);
                return Err(ParseError {
                    line: c.line,
                    column: 1,
                    kind: ParseErrorKind::WrongValueCount {
                        expected: nch,
                        found: k,
                    },
                });
            }
            frames += 1;
        }
        if !c.eat_newline() {
            break;
        }
    }
    if nch == 0 {
        // No channels: frame lines are empty, so the declared count is all there is.
        return Ok((values, declared));
    }
    if frames < declared && policy == FrameCountPolicy::Strict {
        return Err(c.error_here(ParseErrorKind::TooFewFrames {
            declared,
            found: frames,
        }));
    }
    Ok((values, frames))
}
