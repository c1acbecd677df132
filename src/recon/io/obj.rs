//! Wavefront OBJ for meshes: writes `v` and `f` lines (positions printed exactly, 1-based
//! indices); reads `v` and `f` (with `i`, `i/t`, `i//n`, `i/t/n` and negative relative
//! indices, polygons fan-triangulated), ignoring every other statement.
use crate::model::mesh::TriMesh;
use crate::recon::error::ReconError;
use crate::recon::topology::validate_mesh;
use std::io::Write;

const FMT: &str = "OBJ";

/// Writes `mesh` as OBJ text.
pub fn write_mesh<W: Write>(w: &mut W, mesh: &TriMesh) -> Result<(), ReconError> {
    validate_mesh(mesh)?;
    let mut out = std::io::BufWriter::new(w);
    writeln!(
        out,
        "# palpate recon: {} vertices, {} faces",
        mesh.vertices.len(),
        mesh.faces.len()
    )?;
    for p in &mesh.vertices {
        writeln!(out, "v {:?} {:?} {:?}", p[0], p[1], p[2])?;
    }
    for f in &mesh.faces {
        writeln!(
            out,
            "f {} {} {}",
            f[0] as u64 + 1,
            f[1] as u64 + 1,
            f[2] as u64 + 1
        )?;
    }
    out.flush()?;
    Ok(())
}

/// Parses OBJ text into a mesh (vertex positions and triangles only).
pub fn read_mesh(bytes: &[u8]) -> Result<TriMesh, ReconError> {
    let text = std::str::from_utf8(bytes).map_err(|e| {
        ReconError::parse(FMT, format!("not UTF-8 text (byte {})", e.valid_up_to()))
    })?;
    let mut mesh = TriMesh::default();
    let mut poly: Vec<u32> = Vec::new();
    for (no, raw) in text.lines().enumerate() {
        let lineno = no + 1;
        let line = raw.split('#').next().unwrap_or("").trim();
        let mut t = line.split_ascii_whitespace();
        match t.next() {
            Some("v") => {
                let mut p = [0.0; 3];
                for c in &mut p {
                    let tok = t.next().ok_or_else(|| {
                        ReconError::parse(
                            FMT,
                            format!("line {lineno}: vertex with fewer than 3 coordinates"),
                        )
                    })?;
                    *c = tok
                        .parse::<f64>()
                        .ok()
                        .filter(|x| x.is_finite())
                        .ok_or_else(|| {
                            ReconError::parse(FMT, format!("line {lineno}: bad coordinate `{tok}`"))
                        })?;
                }
                mesh.vertices.push(p);
            }
            Some("f") => {
                poly.clear();
                let n = mesh.vertices.len() as i64;
                for tok in t {
                    let first = tok.split('/').next().unwrap_or("");
                    let i: i64 = first.parse().map_err(|_| {
                        ReconError::parse(FMT, format!("line {lineno}: bad face index `{tok}`"))
                    })?;
                    // 1-based, or negative relative to the vertices read so far.
                    let k = if i > 0 { i - 1 } else { n + i };
                    if i == 0 || k < 0 || k >= n || k > u32::MAX as i64 {
                        return Err(ReconError::parse(
                            FMT,
                            format!("line {lineno}: face index {i} out of range (1..={n})"),
                        ));
                    }
                    poly.push(k as u32);
                }
                if poly.len() < 3 {
                    return Err(ReconError::parse(
                        FMT,
                        format!("line {lineno}: face with {} vertices", poly.len()),
                    ));
                }
                for k in 1..poly.len() - 1 {
                    mesh.faces.push([poly[0], poly[k], poly[k + 1]]);
                }
            }
            _ => {}
        }
    }
    Ok(mesh)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip() {
        let m = TriMesh {
            vertices: vec![
                [0.0, 0.0, 0.0],
                [1.0, 1e-300, -0.1],
                [1.0 / 3.0, 2.0, 3e8],
                [7.0, 7.0, 7.0],
            ],
            faces: vec![[0, 1, 2], [2, 1, 3]],
        };
        let mut b = Vec::new();
        write_mesh(&mut b, &m).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(read_mesh(&b).unwrap_or_default(), m);
    }

    #[test]
    fn reads_variants_and_rejects_garbage() {
        let text = "# cube corner\nmtllib x.mtl\nv 0 0 0\nv 1 0 0 1.0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvn 0 0 1\ng g1\nf 1/1/1 2/1/1 3//1 4\nf -4 -2 -1\n";
        let m = read_mesh(text.as_bytes()).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(m.faces, vec![[0, 1, 2], [0, 2, 3], [0, 2, 3]]);
        assert!(read_mesh(b"v 0 0\n").is_err());
        assert!(read_mesh(b"v 0 0 0\nf 1 2 3\n").is_err());
        assert!(read_mesh(b"v 0 0 0\nv 1 0 0\nf 1 2\n").is_err());
        assert!(read_mesh(b"v 0 0 x\n").is_err());
        assert!(read_mesh(&[0xff, 0xfe, 0x00]).is_err());
        // Truncated mid-file: a face referring to vertices not read.
        let mut b = Vec::new();
        let cube = TriMesh {
            vertices: vec![[0.0; 3], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]],
            faces: vec![[0, 1, 2]],
        };
        write_mesh(&mut b, &cube).unwrap_or_else(|e| panic!("{e}"));
        let cut = b.len() - 3; // "f 1 2" without the 3rd index
        assert!(read_mesh(&b[..cut]).is_err());
    }
}
