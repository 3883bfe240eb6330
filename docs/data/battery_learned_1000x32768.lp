% Rules learned by `pomcp-jax learn` (examples of the paper's section 5.2).
% Examples: 90126 raw, 5204 merged; non-covered: 20.2 % of the weight.

% ---- check: 6711/30042 examples not covered (6711 positive, 0 counter); |S_M| = 16758
% candidates: candidates 16758 -> paying 12287 -> distinct 2902 -> bounded 2014 -> relative 1615 -> left 1602; clingo pool 256
% optimal: false (cost 6711, lower bound 3134, gap 3577); seconds: space 0.01, coverage 0.08, reduction 2.74, search 0.17

% ---- advance: 8744/30042 examples not covered (1251 positive, 7493 counter); |S_M| = 16758
% candidates: candidates 16758 -> paying 12184 -> distinct 2850 -> bounded 2810 -> left 2810; clingo pool 256
% optimal: false (cost 8762, lower bound 1450, gap 7312); seconds: space 0.01, coverage 0.08, reduction 0.56, search 16.75
% covers 12752, violates 5006
advance :- L >= 8, guess(L,V), V >= 40.
% covers 12639, violates 4959
advance :- not at_station.
% covers 11243, violates 4513
advance :- L >= 7, guess(L,V), V >= 20, dist_next(D), D <= 2.
% covers 7659, violates 2946
advance :- L >= 5, guess(L,V), V >= 20, dist_next(D), D <= 1.

% ---- recharge: 2792/30042 examples not covered (1972 positive, 820 counter); |S_M| = 16758
% candidates: candidates 16758 -> paying 8444 -> distinct 2179 -> bounded 1021 -> relative 697 -> left 696; clingo pool 696
% optimal: false (cost 2811, lower bound 2627, gap 184); seconds: space 0.01, coverage 0.03, reduction 1.76, search 25.92
% covers 963, violates 733
recharge :- L <= 7, guess(L,V), V <= 40, dist_next(D), D >= 3, at_station.
% covers 242, violates 113
recharge :- L <= 5, guess(L,V), V <= 10, dist_next(D), D >= 2, at_station.
% covers 167, violates 64
recharge :- L <= 4, guess(L,V), V <= 10, at_station.
