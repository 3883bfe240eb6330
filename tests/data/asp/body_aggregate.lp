% expect: 3: aggregate 2 <= #count { R: sampled(R) } in a body is not supported
% aggregates in bodies
east :- #count{ R : sampled(R) } >= 2.
