// Upper layer of examples/delaminated_cantilever.py (gmsh source).
L = 1.0; H = 0.034641016; N = 40;
Point(1) = {0, 0, H/2}; Point(2) = {L, 0, H/2};
Line(1) = {1, 2};
Transfinite Curve{1} = N + 1;
Physical Curve("layer") = {1};
