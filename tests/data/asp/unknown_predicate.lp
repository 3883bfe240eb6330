% expect: 3: unknown predicate rock_value/2 in rock_value(R,V) (not a feature of the domain, an action, or defined by a rule)
% rock_value is not a feature
east :- rock_value(R,V), V >= 50.
