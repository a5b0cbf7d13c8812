"""What every agent process shares on the bus: headers, presence, info, logs, lockstep.

Shell code (it talks to a Bus); the agents' decisions stay in their pure policies.
"""
