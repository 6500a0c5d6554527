//! Line-level G-code parsing: lines through one fixed buffer, words (`G1
//! X10.5 E0.2`) and a fast, correctly rounded decimal reader. What the
//! comments say is read in [`super::comments`].
//!
//! A word is a letter followed by a number (`X-1.25`, `E.5`, `+3`); words may
//! be separated by spaces or not (`G1X10Y5`). `N123` line numbers and a
//! `*checksum` are skipped; `;` starts a comment, `(...)` is an inline comment.
//! Exponents (`1e3`) are not G-code and are not accepted: `X1e3` is the word
//! `X1` followed by the word `E3`.

/// Index of the first `\n` in `s` (eight bytes at a time).
#[inline]
pub(crate) fn find_newline(s: &[u8]) -> Option<usize> {
    const LO: u64 = 0x0101_0101_0101_0101;
    const HI: u64 = 0x8080_8080_8080_8080;
    const NL: u64 = LO * b'\n' as u64;
    let mut i = 0;
    while i + 8 <= s.len() {
        let mut w = [0u8; 8];
        w.copy_from_slice(&s[i..i + 8]);
        let x = u64::from_le_bytes(w) ^ NL;
        // A zero byte of x is a newline in s.
        let z = x.wrapping_sub(LO) & !x & HI;
        if z != 0 {
            return Some(i + (z.trailing_zeros() / 8) as usize);
        }
        i += 8;
    }
    s[i..].iter().position(|&b| b == b'\n').map(|p| i + p)
}

/// Lines of a reader through one fixed buffer: a line is a slice of it, no
/// copy. Lines longer than the buffer are an error for the caller.
pub(crate) struct Lines<R> {
    inner: R,
    buf: Box<[u8]>,
    start: usize,
    end: usize,
    eof: bool,
}

/// What [`Lines::next_line`] found.
pub(crate) enum Line<'a> {
    /// A line without its newline; `false` when the input ended before a
    /// newline.
    Text(&'a [u8], bool),
    /// A line longer than the buffer.
    TooLong,
    /// The end.
    End,
}

impl<R: std::io::Read> Lines<R> {
    /// Lines of `inner` through a buffer of `capacity` bytes.
    pub fn new(inner: R, capacity: usize) -> Self {
        Lines {
            inner,
            buf: vec![0u8; capacity.max(16)].into_boxed_slice(),
            start: 0,
            end: 0,
            eof: false,
        }
    }

    /// The next line.
    pub fn next_line(&mut self) -> std::io::Result<Line<'_>> {
        loop {
            if let Some(p) = find_newline(&self.buf[self.start..self.end]) {
                let a = self.start;
                self.start += p + 1;
                return Ok(Line::Text(&self.buf[a..a + p], true));
            }
            if self.eof {
                if self.start == self.end {
                    return Ok(Line::End);
                }
                let a = self.start;
                self.start = self.end;
                return Ok(Line::Text(&self.buf[a..self.end], false));
            }
            // Move the partial line to the front and read more.
            if self.start > 0 {
                self.buf.copy_within(self.start..self.end, 0);
                self.end -= self.start;
                self.start = 0;
            }
            if self.end == self.buf.len() {
                return Ok(Line::TooLong);
            }
            let n = loop {
                match self.inner.read(&mut self.buf[self.end..]) {
                    Ok(n) => break n,
                    Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
                    Err(e) => return Err(e),
                }
            };
            if n == 0 {
                self.eof = true;
            }
            self.end += n;
        }
    }
}

/// The words of one line: the command and its parameters.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Words {
    /// Command letter (`b'G'`, `b'M'`, `b'T'`), 0 when the line has none.
    pub letter: u8,
    /// Command number (`1` of `G1`, `104` of `M104`); `G92.1` gives 92 and
    /// `sub = 1`.
    pub code: u32,
    /// Sub-code after a dot (`G29.1`), 0 when absent.
    pub sub: u32,
    /// Which parameter letters are present (bit `c - b'A'`).
    seen: u32,
    /// Parameter values by letter.
    vals: [f64; 26],
}

impl Words {
    /// Value of parameter `c` (an upper-case letter), when present.
    #[inline]
    pub fn get(&self, c: u8) -> Option<f64> {
        let i = (c - b'A') as usize;
        if self.seen & (1 << i) != 0 {
            Some(self.vals[i])
        } else {
            None
        }
    }

    /// Whether parameter `c` is present (with or without a value).
    #[inline]
    pub fn has(&self, c: u8) -> bool {
        self.seen & (1 << (c - b'A')) != 0
    }

    /// Whether any of the letters of `cs` is present.
    #[inline]
    pub fn any(&self, cs: &[u8]) -> bool {
        cs.iter().any(|&c| self.has(c))
    }
}

/// Why a line could not be parsed.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum WordError {
    /// A letter without a number after it (`G1 Xabc`).
    Malformed(char),
    /// A number that overflows to infinity.
    NonFinite(char),
}

impl std::fmt::Display for WordError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            WordError::Malformed(c) => write!(f, "malformed word: '{c}' has no number after it"),
            WordError::NonFinite(c) => write!(f, "the number of word '{c}' is not finite"),
        }
    }
}

const POW10: [f64; 23] = [
    1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15, 1e16,
    1e17, 1e18, 1e19, 1e20, 1e21, 1e22,
];

/// Read a decimal number (`[+-]digits[.digits]` or `[+-].digits`) at the
/// start of `s`; returns the value and the bytes used, or `None` when there
/// are no digits. Correctly rounded: the fast path (at most 15 significant
/// digits, at most 22 after the point) is exact; longer numbers go through
/// the standard library's parser.
#[inline]
pub(crate) fn number(s: &[u8]) -> Option<(f64, usize)> {
    let n = s.len();
    let mut i = 0;
    let neg = match s.first() {
        Some(b'-') => {
            i = 1;
            true
        }
        Some(b'+') => {
            i = 1;
            false
        }
        _ => false,
    };
    let start = i;
    // Digits accumulate wrapping: the value is used only when there are at
    // most 15 of them (no wrap, exact in f64).
    let mut mant: u64 = 0;
    while i < n && s[i].is_ascii_digit() {
        mant = mant.wrapping_mul(10).wrapping_add(u64::from(s[i] - b'0'));
        i += 1;
    }
    let int_len = i - start;
    let mut frac = 0;
    if i < n && s[i] == b'.' {
        i += 1;
        let f0 = i;
        while i < n && s[i].is_ascii_digit() {
            mant = mant.wrapping_mul(10).wrapping_add(u64::from(s[i] - b'0'));
            i += 1;
        }
        frac = i - f0;
    }
    if int_len + frac == 0 {
        return None;
    }
    let v = if int_len + frac <= 15 {
        mant as f64 / POW10[frac]
    } else {
        // Rare: long numbers, through the standard library (ASCII digits
        // and at most one point: valid UTF-8).
        let body = std::str::from_utf8(&s[start..i]).ok()?;
        let t = body.strip_suffix('.').unwrap_or(body);
        if t.starts_with('.') {
            format!("0{t}").parse::<f64>().ok()?
        } else {
            t.parse::<f64>().ok()?
        }
    };
    Some((if neg { -v } else { v }, i))
}

impl Words {
    /// No words.
    pub fn new() -> Self {
        Words {
            letter: 0,
            code: 0,
            sub: 0,
            seen: 0,
            vals: [0.0; 26],
        }
    }
}

/// Split a line (without its newline) into words, into `w` (reused from
/// line to line: only what the line sets is valid). Returns the comment text
/// after `;` (trimmed of leading spaces), if any.
#[inline]
pub(crate) fn words<'a>(line: &'a [u8], w: &mut Words) -> Result<Option<&'a [u8]>, WordError> {
    w.letter = 0;
    w.code = 0;
    w.sub = 0;
    w.seen = 0;
    let mut comment = None;
    let mut i = 0;
    let n = line.len();
    while i < n {
        let c = line[i];
        match c {
            b' ' | b'\t' | b'\r' => i += 1,
            b';' => {
                let mut j = i + 1;
                while j < n && line[j] == b' ' {
                    j += 1;
                }
                comment = Some(&line[j..]);
                break;
            }
            b'(' => {
                // Inline comment to the closing parenthesis (or the end).
                while i < n && line[i] != b')' {
                    i += 1;
                }
                i += 1;
            }
            b'*' => break, // checksum: the rest of the line
            _ if c.is_ascii_alphabetic() => {
                let l = c.to_ascii_uppercase();
                i += 1;
                match number(&line[i..]) {
                    Some((v, used)) => {
                        if !v.is_finite() {
                            return Err(WordError::NonFinite(l as char));
                        }
                        if w.letter == 0 && (l == b'G' || l == b'M' || l == b'T') {
                            w.letter = l;
                            let t = &line[i..i + used];
                            // Command number: integer part, and a sub-code after a dot.
                            let (int, sub) = match t.iter().position(|&b| b == b'.') {
                                Some(p) => (&t[..p], &t[p + 1..]),
                                None => (t, &t[t.len()..]),
                            };
                            w.code = digits_u32(int);
                            w.sub = digits_u32(sub);
                        } else if l == b'N' && w.letter == 0 && w.seen == 0 {
                            // line number: skipped
                        } else {
                            let k = (l - b'A') as usize;
                            w.seen |= 1 << k;
                            w.vals[k] = v;
                        }
                        i += used;
                    }
                    None => {
                        // A bare flag letter (`G28 X`, `M84 E`) is allowed when
                        // a separator or the end follows; anything else is
                        // malformed.
                        let next = line.get(i).copied();
                        let flag = match next {
                            None => true,
                            Some(b) => {
                                b == b' '
                                    || b == b'\t'
                                    || b == b'\r'
                                    || b == b';'
                                    || b == b'*'
                                    || b == b'('
                            }
                        };
                        if !flag || w.letter == 0 {
                            return Err(WordError::Malformed(l as char));
                        }
                        let k = (l - b'A') as usize;
                        w.seen |= 1 << k;
                        w.vals[k] = f64::NAN;
                    }
                }
            }
            _ => return Err(WordError::Malformed(c as char)),
        }
    }
    Ok(comment)
}

fn digits_u32(s: &[u8]) -> u32 {
    let mut v: u32 = 0;
    for &b in s {
        if b.is_ascii_digit() {
            v = v.saturating_mul(10).saturating_add(u32::from(b - b'0'));
        }
    }
    v
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_parse_exactly() {
        for (s, want) in [
            ("0", 0.0),
            ("1", 1.0),
            ("-1.5", -1.5),
            ("+2.25", 2.25),
            (".5", 0.5),
            ("-.125", -0.125),
            ("12345.6789", 12345.6789),
            ("3.", 3.0),
            ("0.1", 0.1),
            ("0.000123", 0.000123),
        ] {
            let (v, n) = number(s.as_bytes()).expect(s);
            assert_eq!(v, want, "{s}");
            assert_eq!(n, s.len());
        }
        assert_eq!(
            number(b"123456789012345678901234.5").map(|x| x.0),
            Some(123456789012345678901234.5)
        );
        assert!(number(b"abc").is_none());
        assert!(number(b"-").is_none());
        assert!(number(b".").is_none());
    }

    #[test]
    fn words_split() {
        let mut w = Words::new();
        let c = words(b"G1X10.5 Y-2 E.25 F1200 ; perimeter", &mut w).unwrap();
        assert_eq!((w.letter, w.code), (b'G', 1));
        assert_eq!(w.get(b'X'), Some(10.5));
        assert_eq!(w.get(b'Y'), Some(-2.0));
        assert_eq!(w.get(b'E'), Some(0.25));
        assert_eq!(w.get(b'F'), Some(1200.0));
        assert_eq!(c, Some(&b"perimeter"[..]));
        words(b"N10 G28 X Y*71", &mut w).unwrap();
        assert_eq!((w.letter, w.code), (b'G', 28));
        assert!(w.has(b'X') && w.has(b'Y') && !w.has(b'Z'));
        assert!(words(b"G1 Xabc", &mut w).is_err());
        assert!(words(b"X", &mut w).is_err());
    }
}
