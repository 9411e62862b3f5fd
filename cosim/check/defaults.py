"""The check package's constants, a leaf module (the package and its modules import it)."""

KINDS = ("friction", "plant", "controller", "source")  # the keys of contracts.CONTRACTS
DEFAULT_TIMEOUT = 120.0  # [s] one check may take
DEFAULT_EXAMPLES = 100  # hypothesis examples of the passivity check
