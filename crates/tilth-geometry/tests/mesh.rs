//! TriMesh operations, validation warnings and errors, simple shapes.

use tilth_geometry::*;

/// Unit cube [0,1]³, 8 shared vertices, 12 outward triangles.
pub fn cube() -> TriMesh {
    plate(DVec3::splat(0.5), DVec3::X, DVec3::Y, 1.0, 1.0, 1.0).unwrap()
}

#[test]
fn cube_basics() {
    let m = cube();
    assert_eq!(m.vertices.len(), 8);
    assert_eq!(m.triangles.len(), 12);
    assert!((m.volume() - 1.0).abs() < 1e-12);
    assert!((m.surface_area() - 6.0).abs() < 1e-12);
    assert_eq!(m.aabb(), (DVec3::ZERO, DVec3::ONE));
    let edges = m.edges();
    assert_eq!(edges.len(), 18);
    assert!(edges.iter().all(|e| e.uses.len() == 2 && !e.is_inconsistent()));
    for i in 0..12 {
        let n = m.normal(i);
        assert!((n.length() - 1.0).abs() < 1e-12);
        assert!(n.dot(m.centroid(i) - DVec3::splat(0.5)) > 0.0, "outward");
        assert!((m.area(i) - 0.5).abs() < 1e-12);
    }
    let r = validate(&m).unwrap();
    assert!(r.is_clean_solid() && r.warnings.is_empty());
}

#[test]
fn transform_merge_weld() {
    let m = cube();
    let q = DQuat::from_rotation_z(std::f64::consts::FRAC_PI_2);
    let t = m.transformed(q, DVec3::new(10.0, 0.0, 0.0));
    let (lo, hi) = t.aabb();
    assert!(
        (lo - DVec3::new(9.0, 0.0, 0.0)).length() < 1e-12
            && (hi - DVec3::new(10.0, 1.0, 1.0)).length() < 1e-12
    );
    assert!((t.volume() - 1.0).abs() < 1e-9);

    let mut two = m.clone();
    two.merge(&t);
    assert_eq!((two.vertices.len(), two.triangles.len()), (16, 24));
    let r = validate(&two).unwrap();
    assert_eq!(r.pieces, 2);
    assert!((r.volume - 2.0).abs() < 1e-9);

    // A triangle soup (as from an STL) welds back to 8 vertices.
    let mut soup = TriMesh::default();
    for i in 0..m.triangles.len() {
        let b = soup.vertices.len() as u32;
        soup.vertices.extend(m.triangle(i));
        soup.triangles.push([b, b + 1, b + 2]);
    }
    assert_eq!(soup.vertices.len(), 36);
    assert_eq!(validate(&soup).unwrap().boundary_edges, 36);
    assert_eq!(soup.weld(1e-9), 28);
    assert_eq!(soup.vertices.len(), 8);
    assert!(validate(&soup).unwrap().is_clean_solid());
    // Near-duplicates within the tolerance merge; farther ones do not.
    let mut near = TriMesh::new(vec![DVec3::ZERO, DVec3::splat(1e-7), DVec3::splat(1e-3)], vec![]);
    assert_eq!(near.clone().weld(1e-6), 1);
    assert_eq!(near.weld(1e-8), 0);
}

#[test]
fn zero_area_triangle_is_dropped_with_a_warning() {
    let mut m = cube();
    // A sliver whose three corners are collinear along a cube edge.
    m.vertices.push(DVec3::new(0.5, 0.0, 0.0));
    m.triangles.push([0, 8, 1]);
    let mut cleaned = m.clone();
    let r = validate_and_clean(&mut cleaned, "bin.stl").unwrap();
    assert_eq!(r.degenerate_triangles, vec![12]);
    assert_eq!((r.input_triangles, r.triangles), (13, 12));
    assert_eq!(cleaned.triangles.len(), 12);
    assert_eq!(cleaned.vertices.len(), 8, "unused vertex removed");
    assert!(r.closed && r.inconsistent_edges == 0);
    assert_eq!(r.warnings.len(), 1);
    assert!(r.warnings[0].contains("dropped 1 degenerate"), "{}", r.warnings[0]);
    // validate() reports the same without touching the mesh.
    let r2 = validate(&m).unwrap();
    assert_eq!(r2.degenerate_triangles, vec![12]);
    assert_eq!(m.triangles.len(), 13);
}

#[test]
fn all_degenerate_is_an_error() {
    let m = TriMesh::new(vec![DVec3::ZERO, DVec3::X, DVec3::X * 2.0], vec![[0, 1, 2], [0, 0, 1]]);
    let e = validate(&m).unwrap_err();
    assert!(matches!(e, GeometryError::AllDegenerate { count: 2, .. }), "{e}");
    assert!(e.to_string().contains("all 2 triangles are degenerate"));
}

#[test]
fn flipped_triangle_warns_inconsistent_orientation() {
    let mut m = cube();
    m.triangles[5].swap(1, 2);
    let r = validate(&m).unwrap();
    assert_eq!(r.flipped_triangles, 1);
    assert_eq!(r.inconsistent_edges, 3, "a flipped triangle in a closed shell disagrees on its 3 edges");
    assert_eq!(r.inside_out_pieces, 0);
    let w: Vec<_> = r.warnings.iter().filter(|w| w.contains("inconsistent orientation")).collect();
    assert_eq!(w.len(), 1);
    assert!(w[0].contains("1 triangle(s) appear flipped"), "{}", w[0]);
    assert_eq!(m.orient_consistently(), 1);
    assert!(validate(&m).unwrap().is_clean_solid());

    // Open surface: two triangles of a square, one flipped: one inconsistent edge.
    let sq = rectangle(DVec3::ZERO, DVec3::X, DVec3::Y, 1.0, 1.0).unwrap();
    let mut bad = sq.clone();
    bad.triangles[1].swap(1, 2);
    let r = validate(&bad).unwrap();
    assert_eq!((r.inconsistent_edges, r.flipped_triangles, r.boundary_edges), (1, 1, 4));

    // Inside-out cube: consistent, but inward.
    let mut inv = cube();
    inv.flip();
    let r = validate(&inv).unwrap();
    assert_eq!((r.inconsistent_edges, r.inside_out_pieces), (0, 1));
    assert!(r.volume < 0.0);
    assert!(r.warnings.iter().any(|w| w.contains("inward-pointing")));
    assert_eq!(inv.orient_consistently(), 12);
    assert!((inv.volume() - 1.0).abs() < 1e-12);
}

#[test]
fn non_manifold_edge_warns() {
    // Three triangles sharing the edge (0,1): a "book" with three pages.
    let m = TriMesh::new(
        vec![
            DVec3::ZERO,
            DVec3::X,
            DVec3::new(0.5, 1.0, 0.0),
            DVec3::new(0.5, -1.0, 0.0),
            DVec3::new(0.5, 0.0, 1.0),
        ],
        vec![[0, 1, 2], [1, 0, 3], [1, 0, 4]],
    );
    let r = validate(&m).unwrap();
    assert_eq!(r.non_manifold_edges, 1);
    assert!(!r.closed);
    assert!(r.warnings.iter().any(|w| w.contains("1 non-manifold edge")), "{:?}", r.warnings);
    let e = m.edges().into_iter().find(|e| e.vertices == [0, 1]).unwrap();
    assert!(e.is_non_manifold());
    assert_eq!(e.uses.iter().map(|u| u.triangle).collect::<Vec<_>>(), vec![0, 1, 2]);
    assert_eq!(e.uses.iter().map(|u| u.forward).collect::<Vec<_>>(), vec![true, false, false]);
}

#[test]
fn bad_in_memory_meshes_are_errors() {
    let mut m = cube();
    m.vertices[5].y = f64::NAN;
    let e = validate(&m).unwrap_err();
    assert!(matches!(e, GeometryError::NonFiniteVertex { vertex: 5, .. }), "{e}");
    let msg = e.to_string();
    assert!(msg.contains("vertex 5") && msg.contains("<in-memory mesh>"), "{msg}");
    m.vertices[5].y = f64::INFINITY;
    assert!(matches!(validate(&m), Err(GeometryError::NonFiniteVertex { vertex: 5, .. })));

    let mut m = cube();
    m.triangles[3][1] = 99;
    let e = validate(&m).unwrap_err();
    assert!(
        matches!(e, GeometryError::IndexOutOfRange { triangle: 3, index: 99, vertex_count: 8, .. }),
        "{e}"
    );
    assert!(matches!(validate(&TriMesh::default()), Err(GeometryError::NoTriangles { .. })));
}

#[test]
fn bin_walls_face_inward() {
    let (lo, hi) = (DVec3::new(0.0, 0.0, 0.0), DVec3::new(1.7, 1.1, 0.4));
    let m = open_box(lo, hi).unwrap();
    assert_eq!((m.vertices.len(), m.triangles.len()), (8, 10));
    let r = validate(&m).unwrap();
    assert_eq!((r.boundary_edges, r.non_manifold_edges, r.inconsistent_edges), (4, 0, 0));
    let centre = 0.5 * (lo + hi);
    for i in 0..10 {
        assert!(m.normal(i).dot(centre - m.centroid(i)) > 0.0, "triangle {i} faces outward");
    }
    let floor_area = 1.7 * 1.1;
    let sides = 2.0 * (1.7 + 1.1) * 0.4;
    assert!((m.surface_area() - floor_area - sides).abs() < 1e-12);

    let walls = box_walls(lo, hi).unwrap();
    assert_eq!(walls.len(), 5);
    for (w, mesh) in &walls {
        assert_eq!(mesh.triangles.len(), 2);
        for i in 0..2 {
            assert!((mesh.normal(i) - w.inward_normal()).length() < 1e-12, "{w:?}");
        }
    }
    assert!(open_box(hi, lo).is_err());
    assert!(open_box(lo, DVec3::new(1.0, f64::NAN, 1.0)).is_err());
}

#[test]
fn rectangle_and_plate() {
    let u = DVec3::new(1.0, 1.0, 0.0);
    let v = DVec3::new(0.0, 0.0, 2.0);
    let r = rectangle(DVec3::new(1.0, 2.0, 3.0), u, v, 0.3, 0.2).unwrap();
    assert_eq!(r.triangles.len(), 2);
    assert!((r.surface_area() - 0.06).abs() < 1e-12);
    let n = u.normalize().cross(v.normalize());
    for i in 0..2 {
        assert!((r.normal(i) - n).length() < 1e-12);
    }
    assert!(rectangle(DVec3::ZERO, DVec3::X, DVec3::new(1.0, 1.0, 0.0), 1.0, 1.0).is_err());
    assert!(rectangle(DVec3::ZERO, DVec3::X, DVec3::Y, 0.0, 1.0).is_err());

    // A 300 × 200 × 10 mm blade.
    let p = plate(DVec3::new(1.0, 2.0, 3.0), u, v, 0.3, 0.2, 0.01).unwrap();
    let rep = validate(&p).unwrap();
    assert!(rep.is_clean_solid());
    assert!((rep.volume - 0.3 * 0.2 * 0.01).abs() < 1e-15);
    assert!(plate(DVec3::ZERO, DVec3::X, DVec3::Y, 1.0, 1.0, -1.0).is_err());
}
