"""Reinforcement learning: observations, rewards, attention network, PPO, training, env."""
