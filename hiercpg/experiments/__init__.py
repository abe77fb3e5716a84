"""The paper's Section IV experiments as commands that print tables and write figures and CSVs."""
