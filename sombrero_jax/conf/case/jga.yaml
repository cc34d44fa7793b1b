# @package _global_
# JGA case: as direct, plus an analytic Jupiter gravity assist at the 5.2 AU crossing.
defaults:
  - override /evolution/strategy: ga
case: jga
mission:
  flyby: true
