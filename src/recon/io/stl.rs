//! STL for meshes: writes binary STL (single precision, face normals from the winding);
//! reads binary and ASCII STL, merging vertices with identical coordinates so the result
//! is an indexed mesh again (vertex order: first appearance).
//!
//! A binary file must be exactly `84 + 50·n` bytes for the `n` triangles its header
//! declares; anything else that is not ASCII STL is reported as truncated or corrupt.
use crate::model::mesh::TriMesh;
use crate::recon::error::ReconError;
use crate::recon::topology::validate_mesh;
use std::collections::HashMap;
use std::io::Write;

const FMT: &str = "STL";

fn normal(t: [[f64; 3]; 3]) -> [f32; 3] {
    let u = [t[1][0] - t[0][0], t[1][1] - t[0][1], t[1][2] - t[0][2]];
    let v = [t[2][0] - t[0][0], t[2][1] - t[0][1], t[2][2] - t[0][2]];
    let n = [
        u[1] * v[2] - u[2] * v[1],
        u[2] * v[0] - u[0] * v[2],
        u[0] * v[1] - u[1] * v[0],
    ];
    let l = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
    if l > 0.0 {
        n.map(|c| (c / l) as f32)
    } else {
        [0.0; 3]
    }
}

/// Writes `mesh` as binary STL (coordinates rounded to `f32`). A coordinate beyond `f32`'s
/// range is an error (it would be written as an infinity, which no reader accepts).
pub fn write_binary<W: Write>(w: &mut W, mesh: &TriMesh) -> Result<(), ReconError> {
    validate_mesh(mesh)?;
    let count = u32::try_from(mesh.faces.len())
        .map_err(|_| ReconError::InvalidInput("too many faces for STL".into()))?;
    if let Some(&k) = mesh.faces.iter().flatten().find(|&&k| {
        !mesh.vertices[k as usize]
            .iter()
            .all(|&c| (c as f32).is_finite())
    }) {
        return Err(ReconError::InvalidInput(format!(
            "vertex {k} {:?} is beyond the range of STL's single precision",
            mesh.vertices[k as usize]
        )));
    }
    let mut out = std::io::BufWriter::new(w);
    let mut header = [b' '; 80];
    let tag = b"binary STL, palpate recon";
    header[..tag.len()].copy_from_slice(tag);
    out.write_all(&header)?;
    out.write_all(&count.to_le_bytes())?;
    for i in 0..mesh.faces.len() {
        let t = mesh.triangle(i);
        for c in normal(t) {
            out.write_all(&c.to_le_bytes())?;
        }
        for p in t {
            for c in p {
                out.write_all(&(c as f32).to_le_bytes())?;
            }
        }
        out.write_all(&0u16.to_le_bytes())?;
    }
    out.flush()?;
    Ok(())
}

/// Builds an indexed mesh from triangle corners, merging identical positions.
struct Welder {
    mesh: TriMesh,
    map: HashMap<[u64; 3], u32>,
}

impl Welder {
    fn new() -> Self {
        Welder {
            mesh: TriMesh::default(),
            map: HashMap::new(),
        }
    }

    fn vertex(&mut self, p: [f64; 3]) -> u32 {
        // +0.0 for −0.0 so both merge.
        let key = p.map(|c| (c + 0.0).to_bits());
        let next = self.mesh.vertices.len() as u32;
        let id = *self.map.entry(key).or_insert(next);
        if id == next {
            self.mesh.vertices.push(p);
        }
        id
    }

    fn triangle(&mut self, t: [[f64; 3]; 3]) {
        let f = t.map(|p| self.vertex(p));
        self.mesh.faces.push(f);
    }
}

fn read_binary(bytes: &[u8], n: usize) -> Result<TriMesh, ReconError> {
    let mut w = Welder::new();
    w.mesh.faces.reserve(n);
    for i in 0..n {
        let rec = &bytes[84 + 50 * i..84 + 50 * (i + 1)];
        let f = |k: usize| {
            let o = 12 + 4 * k;
            f32::from_le_bytes([rec[o], rec[o + 1], rec[o + 2], rec[o + 3]]) as f64
        };
        let t = [[f(0), f(1), f(2)], [f(3), f(4), f(5)], [f(6), f(7), f(8)]];
        if !t.iter().flatten().all(|c| c.is_finite()) {
            return Err(ReconError::parse(
                FMT,
                format!("triangle {i} has a non-finite coordinate"),
            ));
        }
        w.triangle(t);
    }
    Ok(w.mesh)
}

fn read_ascii(text: &str) -> Result<TriMesh, ReconError> {
    let mut w = Welder::new();
    let mut t = text.split_ascii_whitespace().peekable();
    let err = |s: String| ReconError::parse(FMT, s);
    if t.next() != Some("solid") {
        return Err(err("ASCII STL must start with `solid`".into()));
    }
    // Skip the optional name up to the first facet (or endsolid).
    while let Some(&tok) = t.peek() {
        if tok == "facet" || tok == "endsolid" {
            break;
        }
        t.next();
    }
    let mut facet = 0usize;
    let keyword =
        |t: &mut std::iter::Peekable<std::str::SplitAsciiWhitespace>, want: &str, facet: usize| {
            match t.next() {
                Some(x) if x == want => Ok(()),
                Some(x) => Err(err(format!(
                    "facet {facet}: expected `{want}`, found `{x}`"
                ))),
                None => Err(err(format!(
                    "facet {facet}: file ends before `{want}` (truncated?)"
                ))),
            }
        };
    let number = |t: &mut std::iter::Peekable<std::str::SplitAsciiWhitespace>, facet: usize| {
        let tok = t.next().ok_or_else(|| {
            err(format!(
                "facet {facet}: file ends inside a number list (truncated?)"
            ))
        })?;
        tok.parse::<f64>()
            .ok()
            .filter(|x| x.is_finite())
            .ok_or_else(|| err(format!("facet {facet}: bad number `{tok}`")))
    };
    loop {
        match t.next() {
            Some("facet") => {
                keyword(&mut t, "normal", facet)?;
                for _ in 0..3 {
                    number(&mut t, facet)?;
                }
                keyword(&mut t, "outer", facet)?;
                keyword(&mut t, "loop", facet)?;
                let mut tri = [[0.0; 3]; 3];
                for corner in &mut tri {
                    keyword(&mut t, "vertex", facet)?;
                    for c in corner.iter_mut() {
                        *c = number(&mut t, facet)?;
                    }
                }
                keyword(&mut t, "endloop", facet)?;
                keyword(&mut t, "endfacet", facet)?;
                w.triangle(tri);
                facet += 1;
            }
            Some("endsolid") => break,
            Some(x) => return Err(err(format!("after facet {facet}: unexpected `{x}`"))),
            None => {
                return Err(err(format!(
                    "no `endsolid` after {facet} facets (truncated?)"
                )))
            }
        }
    }
    Ok(w.mesh)
}

/// Parses a binary or ASCII STL file into an indexed mesh.
pub fn read(bytes: &[u8]) -> Result<TriMesh, ReconError> {
    if bytes.len() >= 84 {
        let n = u32::from_le_bytes([bytes[80], bytes[81], bytes[82], bytes[83]]) as usize;
        if n.checked_mul(50).and_then(|b| b.checked_add(84)) == Some(bytes.len()) {
            return read_binary(bytes, n);
        }
    }
    let head = &bytes[..bytes.len().min(512)];
    let looks_ascii = head.trim_ascii_start().starts_with(b"solid")
        && head.iter().all(|b| b.is_ascii())
        && std::str::from_utf8(bytes).is_ok();
    if looks_ascii {
        if let Ok(text) = std::str::from_utf8(bytes) {
            return read_ascii(text);
        }
    }
    if bytes.len() < 84 {
        return Err(ReconError::parse(
            FMT,
            format!(
                "{} bytes: too short for a binary STL header (84 bytes)",
                bytes.len()
            ),
        ));
    }
    let n = u32::from_le_bytes([bytes[80], bytes[81], bytes[82], bytes[83]]) as u64;
    Err(ReconError::parse(
        FMT,
        format!(
            "binary STL declares {n} triangles ({} bytes) but the file has {} bytes (truncated or corrupt)",
            84 + 50 * n,
            bytes.len()
        ),
    ))
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// The triangles of `m` as coordinates (STL keeps faces in order, not vertex order).
    pub(crate) fn triangles(m: &TriMesh) -> Vec<[[f64; 3]; 3]> {
        (0..m.faces.len()).map(|i| m.triangle(i)).collect()
    }

    /// A tetrahedron with coordinates exact in f32.
    fn tet() -> TriMesh {
        TriMesh {
            vertices: vec![
                [0.0, 0.0, 0.0],
                [0.5, 0.0, 0.0],
                [0.0, 0.25, 0.0],
                [0.0, 0.0, 0.125],
            ],
            faces: vec![[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]],
        }
    }

    #[test]
    fn binary_round_trip() {
        let m = tet();
        let mut b = Vec::new();
        write_binary(&mut b, &m).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(b.len(), 84 + 50 * 4);
        let r = read(&b).unwrap_or_default();
        assert_eq!(triangles(&r), triangles(&m));
        assert_eq!(r.vertices.len(), 4);
        assert!((r.signed_volume() - m.signed_volume()).abs() < 1e-15);
        // Truncated anywhere: an error, never a panic.
        for cut in 0..b.len() {
            assert!(read(&b[..cut]).is_err(), "cut at {cut}");
        }
        let mut longer = b.clone();
        longer.push(0);
        assert!(read(&longer).is_err());
        // Issue 29 (found by the stl_mesh fuzz target): an ASCII STL may hold coordinates
        // beyond f32's range; they were written as infinities, a file nothing reads back.
        let mut far = m.clone();
        far.vertices[2][1] = 1e308;
        let e = write_binary(&mut Vec::new(), &far)
            .err()
            .map(|e| e.to_string());
        let e = e.unwrap_or_default();
        assert!(
            e.contains("vertex 2") && e.contains("single precision"),
            "{e}"
        );
        // The largest f32 is fine.
        far.vertices[2][1] = f32::MAX as f64;
        let mut b = Vec::new();
        write_binary(&mut b, &far).unwrap_or_else(|e| panic!("{e}"));
        assert!(read(&b).is_ok());
    }

    #[test]
    fn ascii_read_and_truncation() {
        let text = "solid t\n facet normal 0 0 -1\n  outer loop\n   vertex 0 0 0\n   vertex 0 0.25 0\n   vertex 0.5 0 0\n  endloop\n endfacet\n facet normal 0 -1 0\n  outer loop\n   vertex 0 0 0\n   vertex 0.5 0 0\n   vertex 0 0 0.125\n  endloop\n endfacet\n facet normal -1 0 0\n  outer loop\n   vertex 0 0 0\n   vertex 0 0 0.125\n   vertex 0 0.25 0\n  endloop\n endfacet\n facet normal 1 1 1\n  outer loop\n   vertex 0.5 0 0\n   vertex 0 0.25 0\n   vertex 0 0 0.125\n  endloop\n endfacet\nendsolid t\n";
        let r = read(text.as_bytes()).unwrap_or_default();
        assert_eq!(triangles(&r), triangles(&tet()));
        assert_eq!(r.vertices.len(), 4);
        let cut = text.find("endsolid").unwrap_or(0);
        assert!(read(&text.as_bytes()[..cut]).is_err());
        assert!(read(&text.as_bytes()[..cut - 40]).is_err());
        assert!(read(b"solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0 nan\n").is_err());
    }
}
