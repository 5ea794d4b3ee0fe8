//! Vector cells: one CSV cell holding a bracketed array of numbers, as pandas `to_csv`
//! writes a column of lists (`[0.33, -0.07, 2.17]`, also JSON) or of numpy arrays
//! (`[ 0.33 -0.07  2.17]`, and nested `[[1. 0.] [0. 1.]]`, perhaps over several lines).
//! Elements are separated by commas and/or whitespace; an element is a number (`nan`, `inf`
//! too) or `null`/`None` (missing: NaN). Every nesting level must be rectangular (a ragged
//! array is an error), so a column has one shape and each element one name: `p[0]`,
//! `R[0][2]` (row-major).

/// A parsed vector cell.
#[derive(Debug, Clone, PartialEq)]
pub struct Vector {
    /// Elements per nesting level (`[3]` for a 3-vector, `[3, 3]` for a 3x3 matrix).
    pub shape: Vec<usize>,
    /// The elements in row-major order.
    pub values: Vec<f64>,
}

/// Why a cell is not a vector: what was expected, at which byte of the cell.
#[derive(Debug, Clone, PartialEq)]
pub struct VectorError {
    pub byte_in_cell: usize,
    pub what: String,
}

/// Whether a cell is written as a vector (starts with `[`).
pub fn is_vector(cell: &str) -> bool {
    cell.starts_with('[')
}

/// Parses a vector cell (see the module docs).
pub fn parse_vector(cell: &str) -> Result<Vector, VectorError> {
    let mut p = Parser { s: cell, at: 0 };
    let v = p.value()?;
    p.skip_space();
    if p.at < cell.len() {
        return Err(p.fail("the end of the cell after the closing `]`"));
    }
    match v {
        Node::List(shape, values) => Ok(Vector { shape, values }),
        Node::Number(_) => Err(VectorError {
            byte_in_cell: 0,
            what: "expected `[` (a vector cell)".into(),
        }),
    }
}

/// The element names of a column `name` of vectors of `shape`, row-major: `p[0]`, `R[0][2]`.
pub fn element_names(name: &str, shape: &[usize]) -> Vec<String> {
    let mut names = vec![name.to_string()];
    for &n in shape {
        names = names
            .iter()
            .flat_map(|b| (0..n).map(move |i| format!("{b}[{i}]")))
            .collect();
    }
    names
}

/// Splits `p[0][2]` into `("p", [0, 2])`; None when the name does not end in `[N]` indices.
pub fn split_indices(name: &str) -> Option<(&str, Vec<usize>)> {
    let mut rest = name;
    let mut idx = Vec::new();
    while let Some(body) = rest.strip_suffix(']') {
        let open = body.rfind('[')?;
        idx.push(body[open + 1..].parse().ok()?);
        rest = &body[..open];
    }
    idx.reverse();
    (!idx.is_empty() && !rest.is_empty()).then_some((rest, idx))
}

enum Node {
    Number(f64),
    List(Vec<usize>, Vec<f64>),
}

struct Parser<'a> {
    s: &'a str,
    at: usize,
}

impl Parser<'_> {
    fn fail(&self, expected: &str) -> VectorError {
        let found = match self.s[self.at..].chars().next() {
            Some(c) => format!("`{c}`"),
            None => "the end of the cell".into(),
        };
        VectorError {
            byte_in_cell: self.at,
            what: format!("expected {expected}, found {found}"),
        }
    }

    fn peek(&self) -> Option<u8> {
        self.s.as_bytes().get(self.at).copied()
    }

    fn skip_space(&mut self) {
        while self.peek().is_some_and(|b| b.is_ascii_whitespace()) {
            self.at += 1;
        }
    }

    fn value(&mut self) -> Result<Node, VectorError> {
        self.skip_space();
        if self.peek() == Some(b'[') {
            self.list()
        } else {
            self.number().map(Node::Number)
        }
    }

    fn number(&mut self) -> Result<f64, VectorError> {
        let start = self.at;
        while self
            .peek()
            .is_some_and(|b| !b.is_ascii_whitespace() && !b"[],".contains(&b))
        {
            self.at += 1;
        }
        let tok = &self.s[start..self.at];
        if tok.is_empty() {
            return Err(self.fail("a number or `[`"));
        }
        if tok == "null" || tok == "None" {
            return Ok(f64::NAN);
        }
        tok.parse().map_err(|_| VectorError {
            byte_in_cell: start,
            what: format!("expected a number, found `{tok}`"),
        })
    }

    fn list(&mut self) -> Result<Node, VectorError> {
        let open = self.at;
        self.at += 1;
        let mut items: Vec<(usize, Node)> = Vec::new();
        let mut comma_ok = false;
        loop {
            self.skip_space();
            match self.peek() {
                Some(b']') => {
                    self.at += 1;
                    break;
                }
                Some(b',') if comma_ok => {
                    self.at += 1;
                    comma_ok = false;
                    continue;
                }
                None => {
                    return Err(VectorError {
                        byte_in_cell: open,
                        what: "this `[` is never closed (expected `]`)".into(),
                    })
                }
                _ => {}
            }
            let at = self.at;
            items.push((at, self.value()?));
            comma_ok = true;
        }
        rectangular(items)
    }
}

/// One list node from its items, which must be all numbers or all lists of one shape.
fn rectangular(items: Vec<(usize, Node)>) -> Result<Node, VectorError> {
    let n = items.len();
    let mut inner: Option<Vec<usize>> = None;
    let mut values = Vec::new();
    for (k, (at, item)) in items.into_iter().enumerate() {
        let (shape, vals) = match item {
            Node::Number(x) => (Vec::new(), vec![x]),
            Node::List(s, v) => (s, v),
        };
        match &inner {
            Some(want) if *want != shape => {
                return Err(VectorError {
                    byte_in_cell: at,
                    what: format!(
                        "a ragged vector: element {k} has shape {}, element 0 has {} (expected \
                         every element of one level to have the same shape)",
                        shape_name(&shape),
                        shape_name(want)
                    ),
                })
            }
            _ => inner = Some(shape),
        }
        values.extend(vals);
    }
    let mut shape = vec![n];
    shape.extend(inner.unwrap_or_default());
    Ok(Node::List(shape, values))
}

/// `[3]`, `[3][3]`, or `a number` for the empty shape.
pub fn shape_name(shape: &[usize]) -> String {
    if shape.is_empty() {
        return "a number".into();
    }
    shape.iter().map(|n| format!("[{n}]")).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ok(s: &str) -> (Vec<usize>, Vec<f64>) {
        let v = parse_vector(s).unwrap();
        (v.shape, v.values)
    }

    #[test]
    fn pandas_lists_numpy_arrays_and_json_arrays_parse() {
        assert_eq!(
            ok("[0.33, -0.07, 2.17]"),
            (vec![3], vec![0.33, -0.07, 2.17])
        );
        assert_eq!(
            ok("[ 0.33 -0.07  2.17]"),
            (vec![3], vec![0.33, -0.07, 2.17])
        );
        assert_eq!(
            ok("[[1. 0.]\n [0. 1.]]"),
            (vec![2, 2], vec![1.0, 0.0, 0.0, 1.0])
        );
        assert_eq!(ok("[[1,2,3],[4,5,6]]").0, vec![2, 3]);
        let (_, v) = ok("[1e-3, nan, null]");
        assert_eq!(v[0], 1e-3);
        assert!(v[1].is_nan() && v[2].is_nan());
        assert_eq!(ok("[]").0, vec![0]);
    }

    #[test]
    fn malformed_cells_say_what_was_expected_and_where() {
        let e = parse_vector("[1, 2").unwrap_err();
        assert_eq!(e.byte_in_cell, 0);
        assert!(e.what.contains("never closed"), "{e:?}");
        let e = parse_vector("[1, x2, 3]").unwrap_err();
        assert_eq!(e.byte_in_cell, 4);
        assert!(e.what.contains("found `x2`"), "{e:?}");
        let e = parse_vector("[[1, 2], [3]]").unwrap_err();
        assert!(e.what.contains("ragged"), "{e:?}");
        let e = parse_vector("[1, 2] 3").unwrap_err();
        assert_eq!(e.byte_in_cell, 7);
        for s in ["[, 1]", "[1,, 2]"] {
            let e = parse_vector(s).unwrap_err();
            assert!(e.what.contains("a number or `[`"), "{s}: {e:?}");
        }
    }

    #[test]
    fn element_names_are_row_major_and_split_back() {
        assert_eq!(element_names("p", &[2]), ["p[0]", "p[1]"]);
        assert_eq!(
            element_names("R", &[2, 2]),
            ["R[0][0]", "R[0][1]", "R[1][0]", "R[1][1]"]
        );
        assert_eq!(split_indices("R[0][12]"), Some(("R", vec![0, 12])));
        assert_eq!(split_indices("position[0]"), Some(("position", vec![0])));
        assert_eq!(split_indices("p"), None);
        assert_eq!(split_indices("p[x]"), None);
        assert_eq!(split_indices("[0]"), None);
    }
}
