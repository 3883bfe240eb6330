% Corridor (examples/corridor.py): the hand policy as rules, for the worked example of
% docs/new_domain.md. Features, from the context as facts: p_door(C,V) -- P(door at cell C)
% as a percentage; p_here(V) -- the same at the agent's cell; offset(C,D) -- C minus the
% agent's cell; likeliest(C) -- C has the largest P(door) (all ties hold).
%
% Open when the door is probably here; otherwise walk towards the likeliest cells
% (C is existential: some likeliest cell lies that way).
open :- p_here(V), V >= 60.
east :- likeliest(C), offset(C,D), D >= 1, p_here(V), V < 60.
west :- likeliest(C), offset(C,D), D <= -1, p_here(V), V < 60.
