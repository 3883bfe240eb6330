% expect: 3: #external foo(1): foo is not a feature of the domain (externals declare context atoms)
% externals declare context atoms only
#external foo(1).
east :- sampled(0).
