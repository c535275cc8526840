<?xml version="1.0" encoding="UTF-8"?>
<!-- A syntactically valid SUMO net with junctions but no lanes. -->
<net version="1.9">
    <location netOffset="0.00,0.00" convBoundary="0.00,0.00,10.00,10.00" origBoundary="0,0,10,10" projParameter="!"/>
    <junction id="A" type="dead_end" x="0.00" y="0.00" incLanes="" intLanes="" shape="0.00,0.00 1.00,0.00 1.00,1.00"/>
</net>
