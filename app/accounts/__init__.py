"""Accounts: passwords (argon2id) and the secrets the console hands out (tokens, client ids).

Below the API and the FHIR facade, which both use it."""
