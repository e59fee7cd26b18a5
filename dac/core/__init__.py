"""The ground layer: configuration and its rules (`config`), angles and relative states
(`geometry`), atomic artifacts (`artifacts`), the paper's transcribed numbers (`paper`).
Imports nothing else of dac.
"""
