"""Topic contract and parameter specs of the TSM control stack."""
