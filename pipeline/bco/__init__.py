"""bco: Behavioral Cloning from Observation as a pipeline of stage commands.

Importing bco has no side effects on the process: the fixed thread counts that make results
independent of the machine are applied where bco computes (`bco.threads`).
"""

__version__ = "0.1.0"
