"""dynmodel.report"""
