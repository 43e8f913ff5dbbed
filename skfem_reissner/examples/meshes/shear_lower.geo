// Lower adherend of the shear test (shear_test_mesh.toml); 48 elements.
L = 50; c = 25; N = 48;
Point(1) = {0, 0, 0}; Point(2) = {L - c, 0, 0}; Point(3) = {L, 0, 0};
Line(1) = {1, 2}; Line(2) = {2, 3};
Transfinite Curve{1} = N * (L - c) / L + 1; Transfinite Curve{2} = N * c / L + 1;
Physical Curve("free") = {1}; Physical Curve("bond") = {2};
