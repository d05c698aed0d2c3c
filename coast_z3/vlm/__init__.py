"""The visual reasoning module: VLM providers, prompts, the constraint-writing reasoner."""
