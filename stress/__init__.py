"""The stability suite (``selfimpact stress``) on top of the engine: hard cases, each judged pass, warn or fail."""
