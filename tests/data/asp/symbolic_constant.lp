% expect: 3: symbolic constant 'high' is not defined (terms are integers and variables; define it with #const or give it with --const high=VALUE)
% high is not an integer
east :- guess(R,high).
