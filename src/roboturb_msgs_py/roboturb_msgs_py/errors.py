"""The one exception type of the message contract."""


class ContractError(ValueError):
    """A message or array does not satisfy the Roboturb message contract.

    The message names what is wrong and where (field, point index, joint name), so that a node
    can log it and report it on ``/diagnostics`` verbatim.
    """
