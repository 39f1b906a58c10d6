"""The policy server: the adaptive cart's DDPG actor over REST (``scancloud policy``).

Its own FastAPI app (:func:`service.policy.app.create_policy_app`) and process
(:func:`service.policy.main.main`, or ``python -m service.policy.main``), apart from the
ingest and query service; settings in :class:`service.policy.settings.PolicySettings`.
"""
