% Rules learned by `pomcp-jax learn` (examples of the paper's section 5.2).
% Examples: 76192 raw, 73917 merged; non-covered: 9.5 % of the weight.

% ---- north: 662/9524 examples not covered (536 positive, 126 counter); |S_M| = 44051; best found over the 300 best candidates
% covers 204, violates 6
north :- target(R), guess(R,V), 60 <= V <= 90, delta_x(R,DX), DX <= 0, delta_y(R,DY), DY >= 1.
% covers 298, violates 121
north :- min_dist(R), guess(R,V), V >= 70, delta_y(R,DY), DY >= 1, num_sampled(N), N <= 0.

% ---- south: 606/9524 examples not covered (524 positive, 82 counter); |S_M| = 44051; best found over the 300 best candidates
% covers 232, violates 12
south :- target(R), guess(R,V), 60 <= V <= 90, delta_x(R,DX), DX <= 0, delta_y(R,DY), DY <= -1.
% covers 151, violates 30
south :- min_dist(R), guess(R,V), 70 <= V <= 80, dist(R,D), D <= 2, delta_y(R,DY), DY <= -1.
% covers 78, violates 42
south :- min_dist(R), guess(R,V), V <= 20, delta_y(R,DY), DY >= 1, num_sampled(N), N <= 0.

% ---- east: 2469/9524 examples not covered (1431 positive, 1038 counter); |S_M| = 44051; best found over the 300 best candidates
% covers 2143, violates 630
east :- dist(R,D), D >= 8, delta_x(R,DX), DX <= -1, num_sampled(N), N >= 25.
% covers 2476, violates 748
east :- not sampled(R), guess(R,V), V <= 60, delta_x(R,DX), DX <= -1, num_sampled(N), N >= 25.
% covers 2069, violates 443
east :- min_dist(R), guess(R,V), V >= 30, dist(R,D), D >= 4, num_sampled(N), N >= 25.
% covers 1858, violates 326
east :- min_dist(R), guess(R,V), V >= 30, delta_x(R,DX), DX >= 1, num_sampled(N), N >= 25.

% ---- west: 88/9524 examples not covered (88 positive, 0 counter); |S_M| = 44051; optimal over the 300 best candidates

% ---- exit: 434/9524 examples not covered (434 positive, 0 counter); |S_M| = 44051; best found over the 300 best candidates

% ---- sample: 43/9524 examples not covered (17 positive, 26 counter); |S_M| = 44051; optimal over the 300 best candidates
% covers 557, violates 26
sample(R) :- guess(R,V), V >= 90, dist(R,D), D <= 0.

% ---- check: 1338/9524 examples not covered (1249 positive, 89 counter); |S_M| = 44051; best found over the 300 best candidates
% covers 314, violates 17
check(R) :- guess(R,V), 60 <= V <= 80, dist(R,D), D <= 0.
% covers 219, violates 58
check(R) :- target(R), min_dist(R), guess(R,V), V <= 60, dist(R,D), D <= 1.
% covers 81, violates 24
check(R) :- target(R), guess(R,V), V <= 40, dist(R,D), D <= 2, delta_x(R,DX), DX <= 0.

% ---- target: 1613/9524 examples not covered (1555 positive, 58 counter); |S_M| = 36952; best found over the 300 best candidates
% covers 2242, violates 131
cand_target(R) :- min_dist(R), guess(R,V), V >= 70, delta_x(R,DX), DX >= 0.
% covers 3046, violates 779
cand_target(R) :- min_dist(R), guess(R,V), V >= 30, num_sampled(N), N <= 0.
% covers 1733, violates 71
cand_target(R) :- best_guess(R), guess(R,V), V >= 70, dist(R,D), D <= 2.
% weak constraints: 185/332 ordering examples respected
1 { target(R) : cand_target(R) } 1 :- cand_target(_).
:~ target(R), min_dist(R), guess(R,X). [-X@1, R, X]
