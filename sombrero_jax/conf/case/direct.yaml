# @package _global_
# Direct case: SEP spiral, solar Oberth manoeuvre at r_SOM, ballistic coast to 200 AU.
case: direct
mission:
  flyby: false
