"""dynmodel.dynamics"""
