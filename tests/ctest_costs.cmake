# Relative run times of the longest tests (seconds under ASan + UBSan, where they matter most).
# A name CTest does not have (a suite built without it) is passed over.
# CTest starts the costliest tests first when it knows their cost, but a clean build has no
# record of earlier runs: without these, the longest tests came last and ran alone (CI time).
set(hmt_test_costs
  "The public A6VM four-quadrant map is fitted within the stated error" 36
  "hmt fit writes the JSON contract and its block drives hmt steady" 28
  "Every shipped design problem: Ipopt and NLopt reach the same optimum, no worse than the base" 12
  "The shipped loader cycle design solves with Ipopt: feasible, below the base design's loss" 11
  "Batch results do not depend on the thread count" 9
  "hmt optimise over 2 MPI ranks (starts, tooth pairs, Pareto points' starts) gives the result of one process" 7
  "hmt simulate runs the shipped cycle problems: JSON totals with the contract fields, the audit closing" 6
  "The same input and thread count give byte-identical CSV and JSON" 6
  "The integer search finds the brute-force optimum of the MathWorks problem on a small lattice" 5
  "hmt sweep over 2 MPI ranks gives the same file as one process, and resumes" 4)
while(hmt_test_costs)
  list(POP_FRONT hmt_test_costs name cost)
  set_tests_properties("${name}" PROPERTIES COST ${cost})
endwhile()
