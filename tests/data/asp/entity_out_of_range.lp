% expect: 3: guess(7,V): entity index 7 is out of range for rock (0..3)
% only rocks 0..3 exist
east :- guess(7,V), V >= 50.
