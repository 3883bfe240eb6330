% The paper's rules (rules/rocksample_paper.lp) with the exit rule of docs/data/rocksample_learned_1000x32768.lp (today's labelling)
cand(R) :- dist(R,D), not sampled(R), D <= 1.
cand(R) :- guess(R,V), not sampled(R), 70 <= V <= 80.
1 { target(R) : cand(R) } 1 :- cand(_).
:~ target(R), dist(R,D). [D@1, R, D]
:~ target(R), min_dist(R), guess(R,V). [-V@2, R, V]
east :- target(R), delta_x(R,D), D >= 1.
west :- target(R), delta_x(R,D), D <= -1.
north :- target(R), delta_y(R,D), D >= 1.
south :- target(R), delta_y(R,D), D <= -1.
check(R) :- target(R), not sampled(R), guess(R,V), V <= 50.
check(R) :- guess(R,V), not sampled(R), dist(R,D), D <= 0, V <= 80.
sample(R) :- target(R), dist(R,D), D <= 0, not sampled(R), guess(R,V), V >= 90.
exit :- delta_x(R,DX), DX <= -1, num_sampled(N), N >= 25.
