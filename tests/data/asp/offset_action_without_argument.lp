% expect: 3: action atom check needs its rock argument (it suggests action 5+argument)
% check needs the rock it checks
check :- sampled(0).
