"""Campaign physics that verify/ checks by its own derivations: the wave paths (wavepaths), the
inertial number and rate limits (inertial), contact fabric (fabric) and the Toyoura grading
(grading; `/usr/bin/python3 -m studies.physics.grading` prints its figures)."""
