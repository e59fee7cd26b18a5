"""Results and what is read from them: the parquet schema and keys (`results`), summaries
over seeds (`summary`), figures and tables (`plotting`), frontiers (`pareto`), reward-weight
searches (`search`).
"""
