% Rules learned by `pomcp-jax learn` (examples of the paper's section 5.2).
% Examples: 15741 raw, 2725 merged; non-covered: 20.5 % of the weight.

% ---- check: 1201/5247 examples not covered (1201 positive, 0 counter); |S_M| = 16758; optimal over the 300 best candidates

% ---- advance: 1571/5247 examples not covered (153 positive, 1418 counter); |S_M| = 16758; best found over the 300 best candidates
% covers 2184, violates 865
advance :- not at_station.
% covers 2258, violates 957
advance :- L >= 8, guess(L,V), V >= 40.
% covers 2395, violates 1044
advance :- L >= 5, guess(L,V), V >= 10, dist_next(D), D <= 2.

% ---- recharge: 459/5247 examples not covered (301 positive, 158 counter); |S_M| = 16758; best found over the 300 best candidates
% covers 144, violates 90
recharge :- L <= 8, guess(L,V), V <= 30, dist_next(D), D >= 4.
% covers 43, violates 13
recharge :- L <= 4, guess(L,V), V <= 30, at_station.
% covers 158, violates 107
recharge :- L <= 7, guess(L,V), V <= 40, dist_next(D), D >= 3, at_station.
