"""The observer's task logic (paper Sec. VI-A): a PDDL domain, problems generated from what the
observer knows, a search-based planner (pyperplan) and the meaning of each plan step."""
