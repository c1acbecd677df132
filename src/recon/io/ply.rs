//! PLY (Stanford polygon format) for meshes and point clouds: writes ASCII or binary
//! little-endian files with `double` coordinates (optional `nx ny nz` normals and a
//! `time` per vertex, `uint` face indices); reads ASCII and both binary byte orders with
//! any scalar types, skipping unknown properties and elements and fan-triangulating
//! polygons.
//!
//! The reader trusts no count: every element count and list length is checked against
//! what the remaining data can hold before anything is allocated, and truncated or
//! corrupt data gives a [`ReconError::Parse`] naming the element and item.
use crate::model::mesh::TriMesh;
use crate::recon::cloud::PointCloud;
use crate::recon::error::ReconError;
use crate::recon::topology::validate_mesh;
use std::io::Write;

const FMT: &str = "PLY";

/// Encoding of a written PLY file.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum PlyFormat {
    /// Human-readable text.
    Ascii,
    /// Little-endian binary (compact, exact).
    #[default]
    BinaryLittleEndian,
}

/// What a PLY file holds: vertices with optional normals and times, and triangles.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PlyData {
    /// Vertex positions.
    pub vertices: Vec<[f64; 3]>,
    /// Per-vertex normals, if the file has `nx ny nz`.
    pub normals: Option<Vec<[f64; 3]>>,
    /// Per-vertex times, if the file has a `time` property.
    pub times: Option<Vec<f64>>,
    /// Triangles (polygons fan-triangulated), indices checked against the vertices.
    pub faces: Vec<[u32; 3]>,
}

impl PlyData {
    /// The mesh (normals and times dropped).
    pub fn into_mesh(self) -> TriMesh {
        TriMesh {
            vertices: self.vertices,
            faces: self.faces,
        }
    }

    /// The vertices as a point cloud (faces dropped).
    pub fn into_cloud(self) -> PointCloud {
        PointCloud {
            points: self.vertices,
            normals: self.normals,
            times: self.times,
        }
    }
}

fn write_ply<W: Write>(
    w: &mut W,
    format: PlyFormat,
    vertices: &[[f64; 3]],
    normals: Option<&[[f64; 3]]>,
    times: Option<&[f64]>,
    faces: Option<&[[u32; 3]]>,
) -> Result<(), ReconError> {
    let mut h = String::from("ply\n");
    h.push_str(match format {
        PlyFormat::Ascii => "format ascii 1.0\n",
        PlyFormat::BinaryLittleEndian => "format binary_little_endian 1.0\n",
    });
    h.push_str("comment palpate recon\n");
    h.push_str(&format!("element vertex {}\n", vertices.len()));
    for p in ["x", "y", "z"] {
        h.push_str(&format!("property double {p}\n"));
    }
    if normals.is_some() {
        for p in ["nx", "ny", "nz"] {
            h.push_str(&format!("property double {p}\n"));
        }
    }
    if times.is_some() {
        h.push_str("property double time\n");
    }
    if let Some(f) = faces {
        h.push_str(&format!("element face {}\n", f.len()));
        h.push_str("property list uchar uint vertex_indices\n");
    }
    h.push_str("end_header\n");
    let mut out = std::io::BufWriter::new(w);
    out.write_all(h.as_bytes())?;
    for (i, p) in vertices.iter().enumerate() {
        let mut vals: Vec<f64> = p.to_vec();
        if let Some(n) = normals {
            vals.extend_from_slice(&n[i]);
        }
        if let Some(t) = times {
            vals.push(t[i]);
        }
        match format {
            PlyFormat::Ascii => {
                let line: Vec<String> = vals.iter().map(|x| format!("{x:?}")).collect();
                writeln!(out, "{}", line.join(" "))?;
            }
            PlyFormat::BinaryLittleEndian => {
                for x in vals {
                    out.write_all(&x.to_le_bytes())?;
                }
            }
        }
    }
    for f in faces.unwrap_or(&[]) {
        match format {
            PlyFormat::Ascii => writeln!(out, "3 {} {} {}", f[0], f[1], f[2])?,
            PlyFormat::BinaryLittleEndian => {
                out.write_all(&[3u8])?;
                for k in f {
                    out.write_all(&k.to_le_bytes())?;
                }
            }
        }
    }
    out.flush()?;
    Ok(())
}

/// Writes `mesh` as PLY (vertices and triangles).
pub fn write_mesh<W: Write>(
    w: &mut W,
    mesh: &TriMesh,
    format: PlyFormat,
) -> Result<(), ReconError> {
    validate_mesh(mesh)?;
    write_ply(w, format, &mesh.vertices, None, None, Some(&mesh.faces))
}

/// Writes `cloud` as PLY (vertices with normals and times when present, no faces).
pub fn write_cloud<W: Write>(
    w: &mut W,
    cloud: &PointCloud,
    format: PlyFormat,
) -> Result<(), ReconError> {
    cloud.validate()?;
    write_ply(
        w,
        format,
        &cloud.points,
        cloud.normals.as_deref(),
        cloud.times.as_deref(),
        None,
    )
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Scalar {
    I8,
    U8,
    I16,
    U16,
    I32,
    U32,
    F32,
    F64,
}

impl Scalar {
    fn parse(s: &str) -> Option<Scalar> {
        Some(match s {
            "char" | "int8" => Scalar::I8,
            "uchar" | "uint8" => Scalar::U8,
            "short" | "int16" => Scalar::I16,
            "ushort" | "uint16" => Scalar::U16,
            "int" | "int32" => Scalar::I32,
            "uint" | "uint32" => Scalar::U32,
            "float" | "float32" => Scalar::F32,
            "double" | "float64" => Scalar::F64,
            _ => return None,
        })
    }

    fn size(self) -> usize {
        match self {
            Scalar::I8 | Scalar::U8 => 1,
            Scalar::I16 | Scalar::U16 => 2,
            Scalar::I32 | Scalar::U32 | Scalar::F32 => 4,
            Scalar::F64 => 8,
        }
    }

    fn is_float(self) -> bool {
        matches!(self, Scalar::F32 | Scalar::F64)
    }
}

#[derive(Debug, Clone)]
enum Kind {
    Scalar(Scalar),
    List { count: Scalar, item: Scalar },
}

#[derive(Debug, Clone)]
struct Property {
    name: String,
    kind: Kind,
}

#[derive(Debug, Clone)]
struct Element {
    name: String,
    count: usize,
    props: Vec<Property>,
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Encoding {
    Ascii,
    Binary { big_endian: bool },
}

/// The body reader: bounds-checked binary cursor or ASCII token stream.
enum Body<'a> {
    Binary {
        data: &'a [u8],
        pos: usize,
        big: bool,
    },
    Ascii {
        tokens: std::str::SplitAsciiWhitespace<'a>,
        remaining: usize,
    },
}

impl Body<'_> {
    /// Bytes (binary) or an upper bound on tokens' bytes (ASCII) left.
    fn remaining(&self) -> usize {
        match self {
            Body::Binary { data, pos, .. } => data.len() - *pos,
            Body::Ascii { remaining, .. } => *remaining,
        }
    }

    fn scalar(&mut self, t: Scalar) -> Option<f64> {
        match self {
            Body::Binary { data, pos, big } => {
                let n = t.size();
                let bytes = data.get(*pos..*pos + n)?;
                *pos += n;
                let mut b8 = [0u8; 8];
                b8[..n].copy_from_slice(bytes);
                if *big {
                    b8[..n].reverse();
                }
                let (b2, b4) = ([b8[0], b8[1]], [b8[0], b8[1], b8[2], b8[3]]);
                Some(match t {
                    Scalar::I8 => b8[0] as i8 as f64,
                    Scalar::U8 => b8[0] as f64,
                    Scalar::I16 => i16::from_le_bytes(b2) as f64,
                    Scalar::U16 => u16::from_le_bytes(b2) as f64,
                    Scalar::I32 => i32::from_le_bytes(b4) as f64,
                    Scalar::U32 => u32::from_le_bytes(b4) as f64,
                    Scalar::F32 => f32::from_le_bytes(b4) as f64,
                    Scalar::F64 => f64::from_le_bytes(b8),
                })
            }
            Body::Ascii { tokens, remaining } => {
                let tok = tokens.next()?;
                *remaining = remaining.saturating_sub(tok.len() + 1);
                let v: f64 = tok.parse().ok()?;
                if !t.is_float() && v.fract() != 0.0 {
                    return None;
                }
                Some(v)
            }
        }
    }
}

fn header_end(bytes: &[u8]) -> Option<(usize, usize)> {
    // The header ends at the line "end_header" (LF or CRLF).
    let key = b"end_header";
    let mut i = 0;
    while i + key.len() <= bytes.len() {
        if &bytes[i..i + key.len()] == key && (i == 0 || bytes[i - 1] == b'\n') {
            let mut j = i + key.len();
            if bytes.get(j) == Some(&b'\r') {
                j += 1;
            }
            if bytes.get(j) == Some(&b'\n') {
                return Some((i, j + 1));
            }
        }
        i += 1;
    }
    None
}

fn parse_header(text: &str) -> Result<(Encoding, Vec<Element>), ReconError> {
    let mut lines = text.lines().map(str::trim);
    if lines.next() != Some("ply") {
        return Err(ReconError::parse(FMT, "missing the `ply` magic line"));
    }
    let mut encoding = None;
    let mut elements: Vec<Element> = Vec::new();
    for (no, line) in lines.enumerate() {
        let lineno = no + 2;
        let mut t = line.split_ascii_whitespace();
        match t.next() {
            None | Some("comment") | Some("obj_info") => {}
            Some("format") => {
                encoding = Some(match (t.next(), t.next()) {
                    (Some("ascii"), Some("1.0")) => Encoding::Ascii,
                    (Some("binary_little_endian"), Some("1.0")) => {
                        Encoding::Binary { big_endian: false }
                    }
                    (Some("binary_big_endian"), Some("1.0")) => {
                        Encoding::Binary { big_endian: true }
                    }
                    _ => {
                        return Err(ReconError::parse(
                            FMT,
                            format!("line {lineno}: unknown format `{line}`"),
                        ))
                    }
                });
            }
            Some("element") => {
                let (Some(name), Some(count)) = (t.next(), t.next()) else {
                    return Err(ReconError::parse(
                        FMT,
                        format!("line {lineno}: bad element `{line}`"),
                    ));
                };
                let count: usize = count.parse().map_err(|_| {
                    ReconError::parse(FMT, format!("line {lineno}: bad element count `{count}`"))
                })?;
                elements.push(Element {
                    name: name.to_string(),
                    count,
                    props: Vec::new(),
                });
            }
            Some("property") => {
                let Some(el) = elements.last_mut() else {
                    return Err(ReconError::parse(
                        FMT,
                        format!("line {lineno}: property before any element"),
                    ));
                };
                let bad =
                    || ReconError::parse(FMT, format!("line {lineno}: bad property `{line}`"));
                let first = t.next().ok_or_else(bad)?;
                let kind = if first == "list" {
                    let count = t.next().and_then(Scalar::parse).ok_or_else(bad)?;
                    let item = t.next().and_then(Scalar::parse).ok_or_else(bad)?;
                    if count.is_float() {
                        return Err(bad());
                    }
                    Kind::List { count, item }
                } else {
                    Kind::Scalar(Scalar::parse(first).ok_or_else(bad)?)
                };
                let name = t.next().ok_or_else(bad)?.to_string();
                el.props.push(Property { name, kind });
            }
            Some("end_header") => break,
            Some(other) => {
                return Err(ReconError::parse(
                    FMT,
                    format!("line {lineno}: unknown header keyword `{other}`"),
                ))
            }
        }
    }
    let encoding = encoding.ok_or_else(|| ReconError::parse(FMT, "no `format` line"))?;
    Ok((encoding, elements))
}

/// Parses a PLY file.
pub fn read(bytes: &[u8]) -> Result<PlyData, ReconError> {
    let (hstart, body_start) = header_end(bytes).ok_or_else(|| {
        ReconError::parse(FMT, "no `end_header` line (not PLY, or truncated header)")
    })?;
    let header = std::str::from_utf8(&bytes[..hstart + "end_header".len()])
        .map_err(|_| ReconError::parse(FMT, "the header is not text"))?;
    let (encoding, elements) = parse_header(header)?;
    let data = &bytes[body_start..];
    let mut body = match encoding {
        Encoding::Binary { big_endian } => Body::Binary {
            data,
            pos: 0,
            big: big_endian,
        },
        Encoding::Ascii => {
            let text = std::str::from_utf8(data)
                .map_err(|_| ReconError::parse(FMT, "ASCII body is not text"))?;
            Body::Ascii {
                tokens: text.split_ascii_whitespace(),
                remaining: text.len(),
            }
        }
    };

    let mut out = PlyData::default();
    let mut raw_faces: Vec<[u32; 3]> = Vec::new();
    let mut saw_vertex = false;
    for el in &elements {
        if el.props.is_empty() {
            if el.count == 0 {
                continue;
            }
            return Err(ReconError::parse(
                FMT,
                format!(
                    "element `{}` has {} items but no properties",
                    el.name, el.count
                ),
            ));
        }
        // Smallest size one item can take: bytes (binary) or "x " per token (ASCII).
        let min_item = match encoding {
            Encoding::Binary { .. } => el
                .props
                .iter()
                .map(|p| match p.kind {
                    Kind::Scalar(s) => s.size(),
                    Kind::List { count, .. } => count.size(),
                })
                .sum::<usize>(),
            Encoding::Ascii => 2 * el.props.len(),
        };
        let need = el.count.checked_mul(min_item);
        let avail = body.remaining() + 1;
        if need.is_none_or(|n| n > avail) {
            return Err(ReconError::parse(
                FMT,
                format!(
                    "element `{}` declares {} items, more than the {} remaining bytes can hold (truncated?)",
                    el.name,
                    el.count,
                    body.remaining()
                ),
            ));
        }
        let find = |n: &str| el.props.iter().position(|p| p.name == n);
        let is_vertex = el.name == "vertex";
        let is_face = el.name == "face";
        let (xyz, nxyz, time) = if is_vertex {
            if saw_vertex {
                return Err(ReconError::parse(FMT, "more than one `vertex` element"));
            }
            saw_vertex = true;
            let xyz = match (find("x"), find("y"), find("z")) {
                (Some(x), Some(y), Some(z)) => [x, y, z],
                _ => return Err(ReconError::parse(FMT, "vertices lack x, y or z")),
            };
            let nxyz = match (find("nx"), find("ny"), find("nz")) {
                (Some(x), Some(y), Some(z)) => Some([x, y, z]),
                _ => None,
            };
            out.vertices.reserve_exact(el.count);
            if nxyz.is_some() {
                out.normals = Some(Vec::with_capacity(el.count));
            }
            let time = find("time");
            if time.is_some() {
                out.times = Some(Vec::with_capacity(el.count));
            }
            (Some(xyz), nxyz, time)
        } else {
            (None, None, None)
        };
        let index_prop = if is_face {
            let p = find("vertex_indices").or_else(|| find("vertex_index"));
            if p.is_none() {
                return Err(ReconError::parse(FMT, "faces lack `vertex_indices`"));
            }
            raw_faces.reserve(el.count);
            p
        } else {
            None
        };
        let mut values: Vec<f64> = vec![0.0; el.props.len()];
        let mut poly: Vec<u32> = Vec::new();
        for item in 0..el.count {
            let trunc = || {
                ReconError::parse(
                    FMT,
                    format!(
                        "element `{}` item {item} of {}: data ends early or holds a bad value",
                        el.name, el.count
                    ),
                )
            };
            for (pi, p) in el.props.iter().enumerate() {
                match p.kind {
                    Kind::Scalar(s) => values[pi] = body.scalar(s).ok_or_else(trunc)?,
                    Kind::List { count, item: it } => {
                        let n = body.scalar(count).ok_or_else(trunc)?;
                        if !(n >= 0.0) {
                            return Err(trunc());
                        }
                        let n = n as usize;
                        let per = match encoding {
                            Encoding::Binary { .. } => it.size(),
                            Encoding::Ascii => 2,
                        };
                        if n.saturating_mul(per) > body.remaining() + 1 {
                            return Err(trunc());
                        }
                        let keep = index_prop == Some(pi);
                        if keep {
                            poly.clear();
                            poly.reserve(n);
                        }
                        for _ in 0..n {
                            let v = body.scalar(it).ok_or_else(trunc)?;
                            if keep {
                                if !(v >= 0.0 && v <= u32::MAX as f64 && v.fract() == 0.0) {
                                    return Err(ReconError::parse(
                                        FMT,
                                        format!("face {item}: bad vertex index {v}"),
                                    ));
                                }
                                poly.push(v as u32);
                            }
                        }
                        if keep {
                            if poly.len() < 3 {
                                return Err(ReconError::parse(
                                    FMT,
                                    format!("face {item} has {} vertices", poly.len()),
                                ));
                            }
                            for k in 1..poly.len() - 1 {
                                raw_faces.push([poly[0], poly[k], poly[k + 1]]);
                            }
                        }
                    }
                }
            }
            if let Some([x, y, z]) = xyz {
                out.vertices.push([values[x], values[y], values[z]]);
                if let (Some([a, b, c]), Some(n)) = (nxyz, out.normals.as_mut()) {
                    n.push([values[a], values[b], values[c]]);
                }
                if let (Some(t), Some(ts)) = (time, out.times.as_mut()) {
                    ts.push(values[t]);
                }
            }
        }
    }
    let nv = out.vertices.len();
    if let Some((i, f)) = raw_faces
        .iter()
        .enumerate()
        .find(|(_, f)| f.iter().any(|&k| k as usize >= nv))
    {
        return Err(ReconError::parse(
            FMT,
            format!("triangle {i} {f:?} refers to a vertex beyond the {nv} vertices"),
        ));
    }
    out.faces = raw_faces;
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn mesh() -> TriMesh {
        TriMesh {
            vertices: vec![
                [0.0, 0.0, 0.0],
                [1.0, 0.1, -2.5e-7],
                [0.3, 1.0 / 3.0, 1e10],
                [-4.0, 5.0, std::f64::consts::PI],
            ],
            faces: vec![[0, 1, 2], [0, 2, 3], [3, 2, 1]],
        }
    }

    fn bytes_of(f: impl FnOnce(&mut Vec<u8>) -> Result<(), ReconError>) -> Vec<u8> {
        let mut v = Vec::new();
        f(&mut v).unwrap_or_else(|e| panic!("{e}"));
        v
    }

    #[test]
    fn mesh_round_trips_in_both_encodings() {
        let m = mesh();
        for fmt in [PlyFormat::Ascii, PlyFormat::BinaryLittleEndian] {
            let b = bytes_of(|w| write_mesh(w, &m, fmt));
            let r = read(&b).unwrap_or_else(|e| panic!("{e}"));
            assert_eq!(r.clone().into_mesh(), m, "{fmt:?}");
            assert!(r.normals.is_none());
        }
    }

    #[test]
    fn cloud_round_trips_with_normals_and_times() {
        let c = PointCloud {
            points: mesh().vertices,
            normals: Some(vec![
                [0.0, 0.0, 1.0],
                [1.0, 0.0, 0.0],
                [0.6, 0.8, 0.0],
                [0.0, -1.0, 0.0],
            ]),
            times: Some(vec![0.0, 0.25, 1.0 / 7.0, 1e-9]),
        };
        for fmt in [PlyFormat::Ascii, PlyFormat::BinaryLittleEndian] {
            let b = bytes_of(|w| write_cloud(w, &c, fmt));
            let r = read(&b).unwrap_or_else(|e| panic!("{e}"));
            assert_eq!(r.into_cloud(), c, "{fmt:?}");
        }
        let plain = PointCloud::new(c.points.clone());
        let b = bytes_of(|w| write_cloud(w, &plain, PlyFormat::BinaryLittleEndian));
        assert_eq!(read(&b).map(|r| r.into_cloud()).ok(), Some(plain));
    }

    #[test]
    fn truncated_or_corrupt_files_are_errors() {
        let m = mesh();
        for fmt in [PlyFormat::Ascii, PlyFormat::BinaryLittleEndian] {
            let b = bytes_of(|w| write_mesh(w, &m, fmt));
            let body = header_end(&b).map(|x| x.1).unwrap_or(0);
            // Every cut inside the body (ASCII: except the final newline) fails.
            let last = if fmt == PlyFormat::Ascii {
                b.len() - 1
            } else {
                b.len()
            };
            for cut in body..last {
                // In ASCII, cutting a number short may still leave a valid number: only
                // cuts that remove whole tokens are sure to fail.
                if fmt == PlyFormat::Ascii && !b[cut - 1].is_ascii_whitespace() {
                    continue;
                }
                assert!(read(&b[..cut]).is_err(), "{fmt:?} cut at {cut}");
            }
            for cut in 0..body {
                assert!(read(&b[..cut]).is_err(), "{fmt:?} header cut at {cut}");
            }
        }
        // A huge declared count does not allocate: rejected up front.
        let evil = b"ply\nformat binary_little_endian 1.0\nelement vertex 1000000000000\nproperty double x\nproperty double y\nproperty double z\nend_header\n\0\0\0\0";
        let e = read(evil).err().map(|e| e.to_string()).unwrap_or_default();
        assert!(e.contains("remaining bytes"), "{e}");
        // A list length beyond the data.
        let mut bad = bytes_of(|w| write_mesh(w, &m, PlyFormat::BinaryLittleEndian));
        let start = header_end(&bad).map(|x| x.1).unwrap_or(0) + 4 * 24;
        bad[start] = 250;
        assert!(read(&bad).is_err());
        // Indices out of range.
        let text = "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 5\n";
        assert!(read(text.as_bytes()).is_err());
        assert!(read(b"not a ply file").is_err());
    }

    #[test]
    fn reads_foreign_layouts() {
        // Floats, extra properties, an unknown element, a quad, CRLF and big-endian.
        let text = "ply\r\nformat ascii 1.0\r\ncomment x\r\nelement vertex 4\r\nproperty float x\r\nproperty float y\r\nproperty float z\r\nproperty uchar red\r\nelement face 1\r\nproperty list uchar int vertex_index\r\nproperty uchar flags\r\nelement extra 1\r\nproperty list uchar float stuff\r\nend_header\r\n0 0 0 255\r\n1 0 0 0\r\n1 1 0 0\r\n0 1 0 0\r\n4 0 1 2 3 7\r\n2 0.5 0.25\r\n";
        let r = read(text.as_bytes()).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(r.vertices.len(), 4);
        assert_eq!(r.faces, vec![[0, 1, 2], [0, 2, 3]]);

        let mut be = b"ply\nformat binary_big_endian 1.0\nelement vertex 1\nproperty float x\nproperty short y\nproperty double z\nend_header\n".to_vec();
        be.extend_from_slice(&1.5f32.to_be_bytes());
        be.extend_from_slice(&(-3i16).to_be_bytes());
        be.extend_from_slice(&0.25f64.to_be_bytes());
        let r = read(&be).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(r.vertices, vec![[1.5, -3.0, 0.25]]);
    }
}
