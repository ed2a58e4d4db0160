"""dynmodel.landmarks"""
