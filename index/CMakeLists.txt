# In-memory indexes (cover trees, R-lists) arrive with the dynamic-database issue.
