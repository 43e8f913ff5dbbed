// Lower layer of examples/delaminated_cantilever.py (gmsh source).
// The example writes the equivalent lower.msh itself (N = 40 elements).
L = 1.0; H = 0.034641016; N = 40; a = 0.3;
Point(1) = {0, 0, -H/2}; Point(2) = {L - a, 0, -H/2}; Point(3) = {L, 0, -H/2};
Line(1) = {1, 2}; Line(2) = {2, 3};
Transfinite Curve{1} = Round(N * (L - a) / L) + 1;
Transfinite Curve{2} = Round(N * a / L) + 1;
Physical Curve("bonded") = {1};
Physical Curve("delaminated") = {2};
