"""Analysis of finished runs: audits of inferred actions, the report, and its figures."""
