% Rules learned by `pomcp-jax learn` (examples of the paper's section 5.2).
% Examples: 15741 raw, 2725 merged; non-covered: 20.4 % of the weight.

% ---- check: 1201/5247 examples not covered (1201 positive, 0 counter); |S_M| = 16758
% candidates: candidates 16758 -> paying 11651 -> distinct 2281 -> bounded 1531 -> left 1507; clingo pool 256
% optimal: false (cost 1201, lower bound 550, gap 651); seconds: space 0.03, coverage 0.05, reduction 0.18, search 0.13

% ---- advance: 1549/5247 examples not covered (223 positive, 1326 counter); |S_M| = 16758
% candidates: candidates 16758 -> paying 11911 -> distinct 2423 -> bounded 2389 -> left 2389; clingo pool 256
% optimal: false (cost 1567, lower bound 246, gap 1321); seconds: space 0.03, coverage 0.05, reduction 0.50, search 10.44
% covers 2184, violates 865
advance :- not at_station.
% covers 2292, violates 992
advance :- L >= 8, guess(L,V), V >= 10, dist_next(D), D <= 3.
% covers 1725, violates 700
advance :- L >= 9, guess(L,V), V >= 30.
% covers 1356, violates 548
advance :- L >= 4, guess(L,V), V >= 40, dist_next(D), D <= 1.

% ---- recharge: 459/5247 examples not covered (301 positive, 158 counter); |S_M| = 16758
% candidates: candidates 16758 -> paying 8132 -> distinct 1796 -> bounded 746 -> left 727; clingo pool 727
% optimal: false (cost 477, lower bound 446, gap 31); seconds: space 0.01, coverage 0.03, reduction 0.20, search 16.38
% covers 144, violates 90
recharge :- L <= 8, guess(L,V), V <= 30, dist_next(D), D >= 4.
% covers 158, violates 107
recharge :- L <= 7, guess(L,V), V <= 40, dist_next(D), D >= 3, at_station.
% covers 43, violates 13
recharge :- L <= 4, guess(L,V), V <= 30, at_station.
