"""What the commands share: parsing argv, composing and checking every cell (`entry`,
`checks`), signals, and the command factory every `dac.<command>` uses.
"""
