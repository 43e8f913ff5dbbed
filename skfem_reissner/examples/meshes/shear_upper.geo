// Upper adherend of the shear test (shear_test_mesh.toml); 48 elements.
L = 50; c = 25; N = 48; t = 2;
Point(1) = {L - c, 0, t}; Point(2) = {L, 0, t}; Point(3) = {2 * L - c, 0, t};
Line(1) = {1, 2}; Line(2) = {2, 3};
Transfinite Curve{1} = N * c / L + 1; Transfinite Curve{2} = N * (L - c) / L + 1;
Physical Curve("bond") = {1}; Physical Curve("free") = {2};
