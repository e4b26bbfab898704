"""Course mode: exercises on the chapters, graded by the verification suite.

- :mod:`refimpl.course.catalog`: the exercises (chapter section, points, hints, functions);
- :mod:`refimpl.course.solutions`: the reference solutions, with nbgrader solution markers;
- :mod:`refimpl.course.build`: ``python -m refimpl.course build DIR`` writes the student
  package (notebooks without the solutions, the starter module, a README);
- grading: ``python -m verification grade DIR`` (:mod:`verification.grade`).
"""
