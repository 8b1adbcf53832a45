"""Accounts: passwords (argon2id) and the secrets the console hands out (tokens, client ids)
(:mod:`.passwords`); creating users and issuing tokens, each with its audit row
(:mod:`.credentials`, which needs the storage layer; not imported here, so that the password
functions stay free of it).

Below the API and the FHIR facade, which both use it."""
