% Rules learned by `pomcp-jax learn` (examples of the paper's section 5.2).
% Examples: 76192 raw, 73917 merged; non-covered: 8.6 % of the weight.

% ---- north: 631/9524 examples not covered (466 positive, 165 counter); |S_M| = 56789
% candidates: candidates 56789 -> paying 30155 -> distinct 20122 -> bounded 5924 -> covered 2095 -> left 2095; clingo pool 256
% optimal: false (cost 655, lower bound 565, gap 90); seconds: space 0.08, coverage 0.54, reduction 4.49, search 3.91
% covers 302, violates 88
north :- target(R), guess(R,V), V >= 60, dist(R,D), D <= 3, delta_y(R,DY), DY >= 1.
% covers 55, violates 18
north :- min_dist(R), guess(R,V), V <= 10, delta_y(R,DY), DY <= -1, num_sampled(N), N <= 0.
% covers 234, violates 109
north :- min_dist(R), guess(R,V), 70 <= V <= 80, delta_y(R,DY), DY >= 1, num_sampled(N), N <= 0.

% ---- south: 603/9524 examples not covered (529 positive, 74 counter); |S_M| = 56789
% candidates: candidates 56789 -> paying 30210 -> distinct 19903 -> bounded 5443 -> covered 2970 -> left 2970; clingo pool 256
% optimal: false (cost 627, lower bound 472, gap 155); seconds: space 0.07, coverage 0.51, reduction 3.77, search 5.46
% covers 232, violates 12
south :- target(R), guess(R,V), V >= 60, delta_x(R,DX), DX <= 0, delta_y(R,DY), DY <= -1.
% covers 151, violates 30
south :- min_dist(R), guess(R,V), 70 <= V <= 80, dist(R,D), D <= 2, delta_y(R,DY), DY <= -1.
% covers 73, violates 34
south :- min_dist(R), guess(R,V), V <= 10, delta_y(R,DY), DY >= 1, num_sampled(N), N <= 0.

% ---- east: 1127/9524 examples not covered (781 positive, 346 counter); |S_M| = 56789
% candidates: candidates 56789 -> paying 31903 -> distinct 21088 -> bounded 10478 -> covered 9586 -> left 9586; clingo pool 256
% optimal: false (cost 1142, lower bound 487, gap 655); seconds: space 0.04, coverage 0.57, reduction 5.02, search 20.25
% covers 343, violates 177
east :- target(R), min_dist(R), delta_x(R,DX), DX >= 1, num_sampled(N), N >= 25.
% covers 643, violates 210
east :- target(R), guess(R,V), V >= 60, delta_x(R,DX), DX >= 1, delta_y(R,DY), DY <= 0.

% ---- west: 88/9524 examples not covered (88 positive, 0 counter); |S_M| = 56789
% candidates: candidates 56789 -> paying 19173 -> distinct 12806 -> bounded 18 -> covered 0 -> left 0; clingo pool 0
% optimal: true (cost 88, proven over the whole space); seconds: space 0.04, coverage 0.38, reduction 0.80, search 0.00

% ---- exit: 1157/9524 examples not covered (215 positive, 942 counter); |S_M| = 56789
% candidates: candidates 56789 -> paying 29571 -> distinct 18195 -> bounded 12183 -> covered 12000 -> left 12000; clingo pool 256
% optimal: false (cost 1162, lower bound 326, gap 836); seconds: space 0.04, coverage 0.33, reduction 10.47, search 86.70
% covers 3444, violates 942
exit :- delta_x(R,DX), DX <= -1, num_sampled(N), N >= 25.

% ---- sample: 43/9524 examples not covered (17 positive, 26 counter); |S_M| = 56789
% candidates: candidates 56789 -> paying 9351 -> distinct 4991 -> bounded 73 -> covered 1 -> relative 1 -> left 1; clingo pool 1
% optimal: true (cost 48, proven over the whole space); seconds: space 0.04, coverage 0.44, reduction 0.49, search 0.01
% covers 557, violates 26
sample(R) :- guess(R,V), V >= 90, dist(R,D), D <= 0.

% ---- check: 1304/9524 examples not covered (1180 positive, 124 counter); |S_M| = 56789
% candidates: candidates 56789 -> paying 25477 -> distinct 17252 -> bounded 7183 -> covered 683 -> relative 650 -> left 616; clingo pool 616
% optimal: false (cost 1339, lower bound 1338, gap 1); seconds: space 0.04, coverage 0.28, reduction 5.17, search 5.88
% covers 190, violates 39
check(R) :- target(R), guess(R,V), V <= 50, dist(R,D), D <= 1.
% covers 340, violates 29
check(R) :- best_guess(R), guess(R,V), V <= 80, dist(R,D), D <= 0.
% covers 161, violates 45
check(R) :- target(R), guess(R,V), V <= 50, dist(R,D), D <= 2, delta_x(R,DX), DX <= 0.
% covers 98, violates 50
check(R) :- target(R), guess(R,V), V <= 50, dist(R,D), D <= 2, delta_y(R,DY), DY >= 1.
% covers 25, violates 46
check(R) :- min_dist(R), best_guess(R), guess(R,V), V <= 0, delta_x(R,DX), DX >= 1.

% ---- target: 1608/9524 examples not covered (1512 positive, 96 counter); |S_M| = 47824
% candidates: candidates 47824 -> paying 23690 -> distinct 15325 -> bounded 8996 -> covered 7904 -> left 7904; clingo pool 256
% optimal: false (cost 1628, lower bound 871, gap 757); seconds: space 0.03, coverage 0.28, reduction 7.77, search 18.38, weak 0.07
% covers 2242, violates 131
cand_target(R) :- min_dist(R), guess(R,V), V >= 70, delta_x(R,DX), DX >= 0.
% covers 3048, violates 774
cand_target(R) :- min_dist(R), guess(R,V), V >= 40, num_sampled(N), N <= 0.
% covers 1802, violates 117
cand_target(R) :- best_guess(R), guess(R,V), V >= 60, dist(R,D), D <= 2, delta_x(R,DX), DX >= 0.
% weak constraints: 187/336 ordering examples respected
1 { target(R) : cand_target(R) } 1 :- cand_target(_).
:~ target(R), min_dist(R), guess(R,X). [-X@1, R, X]
