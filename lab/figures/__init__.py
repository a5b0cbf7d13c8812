"""The paper's planning figures from the shipped scenarios (`anchoring figures`), and the
planning inputs built from a scenario's layout that they (and the planning bench) use."""
