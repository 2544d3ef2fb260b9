# tests: see README.md (layout). Nothing built here yet.
