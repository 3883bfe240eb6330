% expect: 3: symbolic constant 'high' is not supported (terms are integers and variables; define it with #const)
% high is not an integer
east :- guess(R,high).
