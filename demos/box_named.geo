// The paper's gel-in-bath box as a user's own Gmsh script (geometry.geo = "box_named.geo"):
// the quarter of a 5 x 5 mm gel in a 15 x 15 mm bath, cut by the symmetry planes x = 0 and
// y = 0 (geometry.symmetry = "quarter"), quadrilaterals of 0.5 mm.
//
// gelfem reads the physical groups by name: gel and bath (cells), interface, outer and
// symmetry (facets); any further name (e.g. an electrode) is kept for later use. A script
// that sets "Background Field = ..." keeps its own sizes; otherwise gelfem adds its Debye
// grading (geometry.interface_size / bulk_size / growth, a Distance field from the interface),
// which structured (transfinite) blocks such as these ignore. With
//   [geometry] dim = 2, symmetry = "quarter", interface_size = 5e-4, bulk_size = 5e-4
// gelfem's own box (no geo) is the same mesh (tests/test_shapes.py checks it).

g = 2.5e-3;  // half the gel's side (m)
b = 7.5e-3;  // half the bath's side (m)
ng = 5;      // cells across the gel's half side
nb = 10;     // cells across the bath beyond the gel

Point(1) = {0, 0, 0}; Point(2) = {g, 0, 0}; Point(3) = {b, 0, 0};
Point(4) = {0, g, 0}; Point(5) = {g, g, 0}; Point(6) = {b, g, 0};
Point(7) = {0, b, 0}; Point(8) = {g, b, 0}; Point(9) = {b, b, 0};

Line(1) = {1, 2}; Line(2) = {2, 3};    // y = 0
Line(3) = {4, 5}; Line(4) = {5, 6};    // y = g
Line(5) = {7, 8}; Line(6) = {8, 9};    // y = b
Line(7) = {1, 4}; Line(8) = {4, 7};    // x = 0
Line(9) = {2, 5}; Line(10) = {5, 8};   // x = g
Line(11) = {3, 6}; Line(12) = {6, 9};  // x = b

Curve Loop(1) = {1, 9, -3, -7};   Plane Surface(1) = {1};  // the gel
Curve Loop(2) = {2, 11, -4, -9};  Plane Surface(2) = {2};  // the bath beside it
Curve Loop(3) = {3, 10, -5, -8};  Plane Surface(3) = {3};  // above it
Curve Loop(4) = {4, 12, -6, -10}; Plane Surface(4) = {4};  // the corner

Transfinite Curve {1, 3, 5, 7, 9, 11} = ng + 1;
Transfinite Curve {2, 4, 6, 8, 10, 12} = nb + 1;
Transfinite Surface {1, 2, 3, 4};
Recombine Surface {1, 2, 3, 4};

Physical Surface("gel") = {1};
Physical Surface("bath") = {2, 3, 4};
Physical Curve("interface") = {9, 3};
Physical Curve("outer") = {11, 12, 5, 6};
Physical Curve("symmetry") = {1, 2, 7, 8};
